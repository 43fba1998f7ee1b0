// Serial device discovery from /dev, sysfs and /proc. Nothing here opens a device.
#include "ground/io/ports.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <system_error>

#include <fmt/format.h>

#include "ground/error.hpp"

namespace ground::io {

namespace fs = std::filesystem;

namespace {

bool all_digits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
    return std::isdigit(static_cast<unsigned char>(c)) != 0;
  });
}

// First line of a small sysfs or procfs file, "" when absent.
std::string read_line(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  if (in) std::getline(in, line);
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r' || line.back() == ' ')) {
    line.pop_back();
  }
  return line;
}

// What identifies a device node: its device number for character devices (so every name
// of it matches), its inode otherwise (fake trees in tests use regular files).
struct FileKey {
  bool chr = false;
  dev_t rdev = 0;
  dev_t dev = 0;
  ino_t ino = 0;
  bool matches(const struct stat& st) const {
    if (chr) return S_ISCHR(st.st_mode) && st.st_rdev == rdev;
    return st.st_dev == dev && st.st_ino == ino;
  }
};

}  // namespace

HolderScan find_holders(const std::string& device_path, const std::string& proc_root) {
  HolderScan scan;
  struct stat target {};
  if (::stat(device_path.c_str(), &target) != 0) return scan;
  FileKey key;
  key.chr = S_ISCHR(target.st_mode);
  key.rdev = target.st_rdev;
  key.dev = target.st_dev;
  key.ino = target.st_ino;

  std::error_code ec;
  fs::directory_iterator procs(proc_root, ec);
  if (ec) {
    scan.complete = false;
    return scan;
  }
  for (const auto& entry : procs) {
    const std::string pid_text = entry.path().filename().string();
    if (!all_digits(pid_text)) continue;
    std::error_code fec;
    fs::directory_iterator fds(entry.path() / "fd", fec);
    if (fec) {
      // A process that exited meanwhile is not a failure; one we may not look into is.
      if (fec != std::errc::no_such_file_or_directory) scan.complete = false;
      continue;
    }
    for (const auto& fd : fds) {
      struct stat st {};
      if (::stat(fd.path().c_str(), &st) == 0 && key.matches(st)) {
        scan.holders.push_back({std::stoi(pid_text), read_line(entry.path() / "comm")});
        break;
      }
    }
  }
  std::sort(scan.holders.begin(), scan.holders.end(),
            [](const ProcessRef& a, const ProcessRef& b) { return a.pid < b.pid; });
  return scan;
}

namespace {

constexpr const char* kPrefixes[] = {"ttyUSB", "ttyACM", "rfcomm"};

bool is_candidate_name(std::string_view name) {
  for (std::string_view prefix : kPrefixes) {
    if (name.size() > prefix.size() && name.substr(0, prefix.size()) == prefix &&
        all_digits(name.substr(prefix.size()))) {
      return true;
    }
  }
  return false;
}

void fill_sysfs(const PortScanRoots& roots, PortInfo& info) {
  std::error_code ec;
  const fs::path cls = fs::path(roots.sys) / "class" / "tty" / info.name;
  if (!fs::exists(cls, ec)) return;

  // RFCOMM ttys have no device below them but carry the binding as attributes.
  if (const auto addr = read_line(cls / "address"); !addr.empty()) info.bt_address = addr;
  if (const auto ch = read_line(cls / "channel"); all_digits(ch)) info.bt_channel = std::stoi(ch);

  const fs::path device = fs::canonical(cls / "device", ec);
  if (ec) return;
  const fs::path driver = fs::read_symlink(device / "driver", ec);
  if (!ec) info.driver = driver.filename().string();

  // The USB device is an ancestor of the tty's device (interface, then device); stop at
  // the sysfs root and after a few levels.
  const fs::path sys_root = fs::weakly_canonical(roots.sys, ec);
  fs::path dir = device;
  for (int level = 0; level < 8 && !dir.empty() && dir != sys_root && dir != dir.root_path();
       ++level, dir = dir.parent_path()) {
    if (info.driver.empty()) {
      // usb-serial ports carry the driver one level up on some kernels.
      const fs::path d = fs::read_symlink(dir / "driver", ec);
      if (!ec) info.driver = d.filename().string();
    }
    const std::string vendor = read_line(dir / "idVendor");
    if (vendor.empty()) continue;
    UsbInfo usb;
    usb.vendor_id = vendor;
    usb.product_id = read_line(dir / "idProduct");
    usb.manufacturer = read_line(dir / "manufacturer");
    usb.product = read_line(dir / "product");
    usb.serial = read_line(dir / "serial");
    info.usb = std::move(usb);
    break;
  }
}

}  // namespace

PortScanRoots port_scan_roots_from_env() {
  const char* root = std::getenv("GROUND_PORTS_ROOT");
  if (root == nullptr || *root == '\0') return {};
  const fs::path r(root);
  return {(r / "dev").string(), (r / "sys").string(), (r / "proc").string()};
}

std::string port_search_description(const PortScanRoots& roots) {
  const fs::path dev(roots.dev);
  return fmt::format("{}/*, {}*, {}*, {}*", (dev / "serial" / "by-id").string(),
                     (dev / "ttyUSB").string(), (dev / "ttyACM").string(),
                     (dev / "rfcomm").string());
}

std::vector<PortInfo> list_ports(const PortScanRoots& roots) {
  std::map<std::string, PortInfo> found;  // by device path: sorted, each once
  std::error_code ec;

  auto add = [&](const fs::path& path) -> PortInfo& {
    auto [it, inserted] = found.try_emplace(path.string());
    if (inserted) {
      it->second.path = path.string();
      it->second.name = path.filename().string();
    }
    return it->second;
  };

  const fs::path by_id = fs::path(roots.dev) / "serial" / "by-id";
  for (fs::directory_iterator it(by_id, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code rec;
    const fs::path target = fs::canonical(it->path(), rec);
    if (rec) continue;  // a dangling link: the device is gone
    add(target).by_id.push_back(it->path().string());
  }
  ec.clear();
  for (fs::directory_iterator it(roots.dev, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (!is_candidate_name(name)) continue;
    std::error_code rec;
    const fs::path target = fs::canonical(it->path(), rec);
    add(rec ? it->path() : target);
  }

  std::vector<PortInfo> out;
  out.reserve(found.size());
  for (auto& [path, info] : found) {
    std::sort(info.by_id.begin(), info.by_id.end());
    fill_sysfs(roots, info);
    HolderScan scan = find_holders(info.path, roots.proc);
    info.holders = std::move(scan.holders);
    info.busy = !info.holders.empty() ? PortBusy::kBusy
                : scan.complete       ? PortBusy::kFree
                                      : PortBusy::kUnknown;
    out.push_back(std::move(info));
  }
  return out;
}

std::string auto_port(const std::vector<PortInfo>& ports, const PortScanRoots& roots) {
  if (ports.size() == 1) return ports.front().path;
  if (ports.empty()) {
    throw ConfigError(
        fmt::format("no serial port found (looked at {}); plug the adapter in, bind the "
                    "Bluetooth module (rfcomm bind) or give --port rfcomm://MAC",
                    port_search_description(roots)));
  }
  std::string list;
  for (const PortInfo& p : ports) {
    std::string what = p.driver;
    if (p.usb) {
      what +=
          fmt::format("{}USB {}:{}", what.empty() ? "" : ", ", p.usb->vendor_id, p.usb->product_id);
      if (!p.usb->product.empty()) what += " " + p.usb->product;
    }
    if (!p.bt_address.empty())
      what += (what.empty() ? "Bluetooth " : ", Bluetooth ") + p.bt_address;
    if (p.busy == PortBusy::kBusy) what += what.empty() ? "busy" : ", busy";
    list += fmt::format("\n  {}{}", p.path, what.empty() ? "" : "  (" + what + ")");
  }
  throw ConfigError(fmt::format("{} serial ports found, name one:{}", ports.size(), list));
}

}  // namespace ground::io
