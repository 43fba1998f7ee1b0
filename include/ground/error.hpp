// Error types shared by the whole project.
//
// Configuration and construction errors throw ConfigError with a message that names the
// offending source (file and field, or option), the value and the allowed range. I/O uses
// std::error_code; decoding returns results and bumps counters (never throws).
#pragma once

#include <stdexcept>
#include <string>

namespace ground {

// A configuration value, file, command-line value or constructor argument is invalid.
// The CLI maps it to exit code 2 before anything is opened or sent.
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace ground
