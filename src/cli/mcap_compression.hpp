// --mcap-compression: how the MCAP export's chunks are compressed (zstd by default, or none).
// The codec lives here, in the binary: ground::core's MCAP writer takes it as a function.
#pragma once

#include <CLI/CLI.hpp>

#include <string>

#include "ground/mcap.hpp"

namespace ground::cli {

// "zstd": libzstd at level kMcapZstdLevel; "none": uncompressed chunks.
inline constexpr int kMcapZstdLevel = 3;
mcap::Compression mcap_compression(const std::string& name);

// Adds --mcap-compression (one of zstd, none; default zstd) to `section`, needing `mcap`.
CLI::Option* add_mcap_compression_option(CLI::App& section, std::string& value, CLI::Option* mcap);

}  // namespace ground::cli
