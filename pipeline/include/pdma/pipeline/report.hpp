// The pipeline report (OUT/report.md): Markdown with the dataset, training, evaluation and simulation tables, the
// figures, decision events, settling times, wall times, the exact commands, configs and seeds, the machine and the
// timestamps. Built only from the step stamps (stamp.hpp), so it describes how each output was actually made.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "pdma/pipeline/config.hpp"
#include "pdma/pipeline/stamp.hpp"

namespace pdma::pipeline {

/// What the report is made from.
struct ReportContext {
  const PipelineConfig* config = nullptr;
  std::vector<Stamp> stamps;            ///< every step but the report, in pipeline order
  std::filesystem::path out_dir;
  std::string command_line;             ///< how the pipeline was invoked
  std::string config_text;              ///< the config file as written
};

/// The machine, as one line: host, OS, CPU model, cores, memory.
std::string machine_description();

/// The report as Markdown (figures linked relative to the output folder).
std::string write_report(const ReportContext& context);

}  // namespace pdma::pipeline
