// pdma plot RUN.h5 [--out DIR]: Fig. 7 (frequencies, voltages, power sharing) and Fig. 6 (communication graph
// stages with the pinned DGs) of a run file, as PNG through gnuplot.
#include <filesystem>
#include <iostream>
#include <string>

#include "command.hpp"
#include "pdma/simulation/plot.hpp"
#include "pdma/simulation/run_file.hpp"

// A named namespace, not an anonymous one: the pdma target is a unity build (cli/CMakeLists.txt).
namespace pdma::cli::plot_cmd {
const pdma::cli::Registration reg{"plot", [](CLI::App& app) {
  auto* sub = app.add_subcommand("plot", "Draw Fig. 7 and Fig. 6 of a run file as PNG (needs gnuplot)");
  auto run = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  sub->add_option("run", *run, "Run file (HDF5) written by pdma simulate")->required();
  sub->add_option("--out", *out, "Output folder (default: the run file's folder)");
  sub->callback([run, out] {
    namespace fs = std::filesystem;
    const pdma::simulation::RunData data = pdma::simulation::read_run(*run);
    const fs::path dir = out->empty() ? fs::absolute(fs::path(*run)).parent_path() : fs::path(*out);
    for (const auto& f : pdma::simulation::plot_run(data, dir, fs::path(*run).stem().string()))
      std::cout << f.string() << '\n';
  });
}};
}  // namespace pdma::cli::plot_cmd
