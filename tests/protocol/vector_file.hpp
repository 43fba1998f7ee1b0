// Reader for the golden vector files in protocol/vectors/ (format: gen_vectors.py).
#pragma once

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace ground::test {

struct VectorFile {
  std::string path;
  std::string type;  // message name, e.g. "TELEMETRY"
  uint16_t seq = 0;
  uint8_t header_version = 1;
  std::map<std::string, std::string> fields;  // raw wire values as written
  std::vector<uint8_t> frame;                 // exact wire bytes, delimiter included

  bool has(const std::string& key) const { return fields.count(key) != 0; }
  const std::string& at(const std::string& key) const {
    auto it = fields.find(key);
    if (it == fields.end()) {
      throw std::runtime_error(path + ": missing field " + key);
    }
    return it->second;
  }
  double num(const std::string& key) const { return std::stod(at(key)); }
  long long integer(const std::string& key) const { return std::stoll(at(key), nullptr, 0); }
  float f32(const std::string& key) const { return std::strtof(at(key).c_str(), nullptr); }
};

inline std::vector<uint8_t> parse_hex(const std::string& text) {
  std::vector<uint8_t> out;
  for (size_t i = 0; i < text.size();) {
    if (text[i] == ' ') {
      ++i;
      continue;
    }
    out.push_back(static_cast<uint8_t>(std::stoul(text.substr(i, 2), nullptr, 16)));
    i += 2;
  }
  return out;
}

inline VectorFile read_vector(const std::filesystem::path& path) {
  VectorFile v;
  v.path = path.string();
  std::ifstream in(path);
  if (!in) {
    throw std::runtime_error("cannot open " + v.path);
  }
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') {
      continue;
    }
    const size_t eq = line.find(" = ");
    if (eq == std::string::npos) {
      throw std::runtime_error(v.path + ": bad line '" + line + "'");
    }
    const std::string key = line.substr(0, eq);
    const std::string value = line.substr(eq + 3);
    if (key == "type") {
      v.type = value;
    } else if (key == "seq") {
      v.seq = static_cast<uint16_t>(std::stoul(value, nullptr, 0));
    } else if (key == "header_version") {
      v.header_version = static_cast<uint8_t>(std::stoul(value, nullptr, 0));
    } else if (key == "frame") {
      v.frame = parse_hex(value);
    } else {
      v.fields[key] = value;
    }
  }
  return v;
}

// Every vector file, sorted by name.
inline std::vector<VectorFile> all_vectors() {
  std::vector<std::filesystem::path> paths;
  for (const auto& entry : std::filesystem::directory_iterator(GROUND_VECTORS_DIR)) {
    if (entry.path().extension() == ".txt") {
      paths.push_back(entry.path());
    }
  }
  std::sort(paths.begin(), paths.end());
  std::vector<VectorFile> out;
  for (const auto& p : paths) {
    out.push_back(read_vector(p));
  }
  return out;
}

}  // namespace ground::test
