// The JSON form of a pinning answer (result_json.hpp).
#include "pdma/pinning/result_json.hpp"

#include <string>
#include <vector>

namespace pdma::pinning {

nlohmann::json result_json(const PinningResult& r, std::string_view solver) {
  nlohmann::json j;
  std::vector<int> ids;
  for (int p : r.pinning) ids.push_back(p + 1);
  j["pinning"] = ids;
  j["cardinality"] = r.cardinality;
  j["lambda_min"] = r.lambda_min;
  j["rate"] = r.rate;
  j["feasible"] = r.feasible;
  j["optimal"] = r.optimal;
  if (solver == "exact") {  // proven bounds: k* >= the first, lambda_min at this cardinality <= the second
    j["cardinality_lower_bound"] = r.cardinality_lower_bound;
    j["lambda_upper_bound"] = r.lambda_upper_bound;
    j["stopped"] = r.stopped;
  }
  j["solver"] = std::string(solver);
  j["elapsed_us"] = r.elapsed_s * 1e6;
  return j;
}

}  // namespace pdma::pinning
