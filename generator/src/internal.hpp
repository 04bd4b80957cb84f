// Helpers shared by the generator's sources (not installed).
#pragma once

#include <filesystem>

namespace pdma::generator {

/// fsyncs the directory holding `file` (makes a rename durable).
void sync_directory(const std::filesystem::path& file);

}  // namespace pdma::generator
