// Figures of a run through gnuplot: Fig. 7 of the paper (DG frequencies, voltages and real-power sharing mp*P
// against time) and Fig. 6 (the communication graph of every stage, circular layout, pinned DGs highlighted).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "pdma/core/gnuplot.hpp"  // find_gnuplot()
#include "pdma/simulation/run_file.hpp"

namespace pdma::simulation {

/// Writes <out_dir>/<stem>-fig7.png and <out_dir>/<stem>-fig6.png (creating out_dir) and returns their paths.
/// Data and script files go to a temporary folder that is removed afterwards. Throws std::runtime_error when
/// gnuplot fails (with its error output).
std::vector<std::filesystem::path> plot_run(const RunData& run, const std::filesystem::path& out_dir,
                                            const std::string& stem);

}  // namespace pdma::simulation
