#include "mcap_compression.hpp"

#include <fmt/format.h>
#include <zstd.h>

#include <stdexcept>
#include <vector>

#include "ground/error.hpp"
#include "options.hpp"

namespace ground::cli {

mcap::Compression mcap_compression(const std::string& name) {
  if (name == "none") return {};
  if (name != "zstd")
    throw ConfigError(fmt::format("--mcap-compression: {} is not zstd or none", name));
  return {"zstd", [](std::span<const std::uint8_t> in) {
            std::vector<std::uint8_t> out(ZSTD_compressBound(in.size()));
            const std::size_t n =
                ZSTD_compress(out.data(), out.size(), in.data(), in.size(), kMcapZstdLevel);
            // With a ZSTD_compressBound buffer only an allocation failure can fail it.
            if (ZSTD_isError(n) != 0u)
              throw std::runtime_error(fmt::format("zstd: {}", ZSTD_getErrorName(n)));
            out.resize(n);
            return out;
          }};
}

CLI::Option* add_mcap_compression_option(CLI::App& section, std::string& value, CLI::Option* mcap) {
  CLI::Option* opt =
      section
          .add_option("--mcap-compression", value,
                      fmt::format("How --mcap compresses its chunks: zstd (level {}, what "
                                  "Foxglove and PlotJuggler read) or none",
                                  kMcapZstdLevel))
          ->default_val("zstd")
          ->needs(mcap);
  return one_of(opt, {"zstd", "none"});
}

}  // namespace ground::cli
