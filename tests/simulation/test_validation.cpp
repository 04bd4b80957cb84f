// External validation of the inverter model: cases/dg4.json (the Bidram et al. 2014 4-DG system) with Pogaku's
// published inverter equations, integrated from the all-zero state to t = 1 s, against the reference state of
// ORNL GridKit's microgrid example (examples/PowerElectronics/Microgrid, its `true_vec`: a MATLAB ODE solution at
// 1e-12 tolerances; the numbers, SI, are in tests/data/simulation/gridkit_dg4_state_t1s.csv). GridKit's own test
// of that vector uses 1e-4 on its relative-error metric ||x - x_ref||_2 / ||x_ref||_2.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "pdma/microgrid/case.hpp"
#include "pdma/microgrid/model.hpp"
#include "pdma/simulation/integrator.hpp"
#include "pdma/simulation/microgrid_plant.hpp"

namespace ps = pdma::simulation;
namespace pm = pdma::microgrid;

namespace {

const std::string kSrc = PDMA_SOURCE_DIR;

std::map<std::string, double> read_reference() {
  std::ifstream in(kSrc + "/tests/data/simulation/gridkit_dg4_state_t1s.csv");
  std::map<std::string, double> ref;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("name,", 0) == 0) continue;
    const auto comma = line.find(',');
    ref[line.substr(0, comma)] = std::stod(line.substr(comma + 1));
  }
  return ref;
}

/// The state of dg4 at t = 1 s from zero under primary control, with every DG running `inv`, in SI units keyed
/// as the reference file.
std::map<std::string, double> dg4_at_one_second(pm::InverterModel inv) {
  const pm::Case c = pm::with_inverter_model(pm::load_case(kSrc + "/cases/dg4.json"), inv);
  ps::MicrogridPlant plant(pm::Model(c, pm::ControlMode::Primary));
  const pm::Model& m = plant.model();
  ps::IntegratorSettings s;
  s.rtol = 1e-11;
  s.atol = 1e-13;  // p.u. states are O(1)
  s.max_steps = 1000000;
  ps::Integrator integ(plant, s);
  integ.reinit(0.0, m.zero_state());
  const Eigen::VectorXd x = integ.advance(1.0);
  const double Vb = c.base.V_V, Ib = c.base.S_VA / c.base.V_V, Sb = c.base.S_VA, wb = c.base.omega();
  // Unit conversion: voltages x V_base, currents x I_base = S_base / V_base, powers x S_base; the voltage-PI
  // integrator phi [p.u. s] x V_base [V s], the current-PI integrator gamma x I_base [A s] (Kiv phi is a current,
  // Kic gamma a voltage, eq. 3-4 of the controllers).
  std::map<std::string, double> out;
  const char* names[] = {"delta", "P", "Q", "phid", "phiq", "gammad", "gammaq", "ild", "ilq", "vod", "voq", "iod", "ioq"};
  const double scale[] = {1.0, Sb, Sb, Vb, Vb, Ib, Ib, Ib, Ib, Vb, Vb, Ib, Ib};
  for (int k = 0; k < c.n_dgs(); ++k)
    for (int i = 0; i < pm::kDgStates; ++i) {
      if (k == c.reference_dg && i == 0) continue;  // the reference angle is not a state of GridKit's vector
      out["DG" + std::to_string(k + 1) + "_" + names[i]] = x(m.dg_state(k, static_cast<pm::DgState>(i))) * scale[i];
    }
  for (std::size_t l = 0; l < c.lines.size(); ++l) {
    out["line" + std::to_string(l + 1) + "_iD"] = x(m.line_state(static_cast<int>(l), 0)) * Ib;
    out["line" + std::to_string(l + 1) + "_iQ"] = x(m.line_state(static_cast<int>(l), 1)) * Ib;
  }
  for (std::size_t l = 0; l < c.loads.size(); ++l) {
    out["load" + std::to_string(l + 1) + "_iD"] = x(m.load_state(static_cast<int>(l), 0)) * Ib;
    out["load" + std::to_string(l + 1) + "_iQ"] = x(m.load_state(static_cast<int>(l), 1)) * Ib;
  }
  const int r = c.reference_dg;
  out["omega_com"] = (x(m.omega_nl_state(r)) - c.dgs[static_cast<std::size_t>(r)].mp * x(m.dg_state(r, pm::DgState::P))) * wb;
  const Eigen::MatrixXd v = m.bus_voltages(x);
  for (int b = 0; b < c.n_buses(); ++b) {
    out["bus" + std::to_string(b + 1) + "_vD"] = v(b, 0) * Vb;
    out["bus" + std::to_string(b + 1) + "_vQ"] = v(b, 1) * Vb;
  }
  return out;
}

/// GridKit's metric ||x - x_ref||_2 / ||x_ref||_2 over every entry of the reference.
double gridkit_metric(const std::map<std::string, double>& ref, const std::map<std::string, double>& got) {
  double num = 0.0, den = 0.0;
  for (const auto& [k, v] : ref) {
    const double d = got.at(k) - v;
    num += d * d;
    den += v * v;
  }
  return std::sqrt(num / den);
}

}  // namespace

TEST(Validation, Dg4PogakuFromZeroMatchesGridKitReferenceAtOneSecond) {
  const auto ref = read_reference();
  ASSERT_EQ(ref.size(), 12u + 3 * 13u + 6u + 4u + 1u + 8u);  // the file's 70 entries
  const auto got = dg4_at_one_second(pm::InverterModel::Pogaku);
  for (const auto& [k, v] : ref) ASSERT_TRUE(got.count(k)) << k;
  // GridKit's own acceptance: 1e-4 on its metric.
  const double metric = gridkit_metric(ref, got);
  EXPECT_LT(metric, 1e-4);
  std::printf("GridKit metric ||x - x_ref|| / ||x_ref|| = %.3e\n", metric);
  // PDMA_VALIDATION_CSV=<file>: the side-by-side table of docs/validation.md.
  if (const char* out = std::getenv("PDMA_VALIDATION_CSV")) {
    std::ofstream csv(out);
    csv.precision(10);
    csv << "name,pdma,gridkit,relative\n";
    for (const auto& [k, v] : ref) csv << k << ',' << got.at(k) << ',' << v << ',' << std::abs(got.at(k) - v) / std::abs(v) << '\n';
  }
  // Every P, Q, vo, il, io of every DG and every line current within 2e-4 relative, the small quadrature
  // components (vo_q ~ 1e-4 V against vo_d ~ 360 V) relative to the magnitude of their d-q pair.
  auto pair_mag = [&](const std::string& key) {
    const std::string base = key.substr(0, key.size() - 1);
    const char last = key.back();
    const char other = last == 'd' ? 'q' : last == 'q' ? 'd' : last == 'D' ? 'Q' : 'D';
    return std::hypot(ref.at(key), ref.at(base + other));
  };
  for (const auto& [k, v] : ref) {
    const bool dg_power = k.find("_P") != std::string::npos || k.find("_Q") != std::string::npos;
    const bool dq = k.find("_vo") != std::string::npos || k.find("_il") != std::string::npos ||
                    k.find("_io") != std::string::npos || k.rfind("line", 0) == 0;
    if (!dg_power && !dq) continue;
    const double scale = dg_power ? std::abs(v) : pair_mag(k);
    EXPECT_LT(std::abs(got.at(k) - v) / scale, 2e-4) << k << ": pdma " << got.at(k) << ", GridKit " << v;
  }
}

TEST(Validation, Dg4BusRegulatedVariantDepartsFromTheReference) {
  // The bus-regulated variant (P, Q at the bus, coupling drop compensated) is a different model: it must not
  // pass the same check (P of DG1 +2.4 %, Q of DG2 -8.6 % against the reference).
  const auto ref = read_reference();
  const auto got = dg4_at_one_second(pm::InverterModel::BusRegulated);
  EXPECT_GT(gridkit_metric(ref, got), 1e-3);
  EXPECT_GT(std::abs(got.at("DG2_Q") / ref.at("DG2_Q") - 1.0), 0.05);
}
