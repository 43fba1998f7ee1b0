// `ground ports`: list candidate serial devices with what is known of each, without opening
// any of them (see ground/io/ports.hpp).
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ground/io/ports.hpp"
#include "options.hpp"

namespace ground::cli {
namespace {

const char* busy_word(io::PortBusy b) {
  switch (b) {
    case io::PortBusy::kFree:
      return "free";
    case io::PortBusy::kBusy:
      return "busy";
    case io::PortBusy::kUnknown:
      return "unknown";
  }
  return "unknown";
}

std::string holders_text(const std::vector<io::ProcessRef>& holders) {
  std::string out;
  for (const auto& h : holders) {
    out += fmt::format("{}pid {} ({})", out.empty() ? "" : ", ", h.pid, h.command);
  }
  return out;
}

nlohmann::json to_json(const std::vector<io::PortInfo>& ports, const io::PortScanRoots& roots) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& p : ports) {
    nlohmann::json j;
    j["path"] = p.path;
    j["name"] = p.name;
    j["by_id"] = p.by_id;
    j["driver"] = p.driver.empty() ? nlohmann::json() : nlohmann::json(p.driver);
    if (p.usb) {
      j["usb"] = {{"vendor_id", p.usb->vendor_id},
                  {"product_id", p.usb->product_id},
                  {"manufacturer", p.usb->manufacturer},
                  {"product", p.usb->product},
                  {"serial", p.usb->serial}};
    } else {
      j["usb"] = nullptr;
    }
    if (!p.bt_address.empty() || p.bt_channel >= 0) {
      j["bluetooth"] = {
          {"address", p.bt_address},
          {"channel", p.bt_channel >= 0 ? nlohmann::json(p.bt_channel) : nlohmann::json()}};
    } else {
      j["bluetooth"] = nullptr;
    }
    j["busy"] = busy_word(p.busy);
    nlohmann::json holders = nlohmann::json::array();
    for (const auto& h : p.holders) holders.push_back({{"pid", h.pid}, {"command", h.command}});
    j["holders"] = holders;
    list.push_back(std::move(j));
  }
  return {{"ports", list}, {"searched", io::port_search_description(roots)}};
}

void print_text(const std::vector<io::PortInfo>& ports, const io::PortScanRoots& roots) {
  if (ports.empty()) {
    fmt::print(
        "No serial ports found (looked at {}).\n"
        "A USB serial adapter appears as /dev/ttyUSB* or /dev/ttyACM* when plugged in. A "
        "Bluetooth robot needs no binding: --port rfcomm://AA:BB:CC:DD:EE:FF[/CHANNEL]. For the "
        "emulator, run `ground emu --pty` and use the path it prints.\n",
        io::port_search_description(roots));
    return;
  }
  fmt::print("{} serial port{} found:\n", ports.size(), ports.size() == 1 ? "" : "s");
  for (const auto& p : ports) {
    std::vector<std::string> facts;
    if (!p.driver.empty()) facts.push_back("driver " + p.driver);
    if (p.usb) {
      facts.push_back(fmt::format("USB {}:{}", p.usb->vendor_id, p.usb->product_id));
      std::string name = p.usb->manufacturer;
      if (!p.usb->product.empty()) name += (name.empty() ? "" : " ") + p.usb->product;
      if (!name.empty()) facts.push_back(name);
      if (!p.usb->serial.empty()) facts.push_back("serial " + p.usb->serial);
    }
    if (!p.bt_address.empty()) {
      facts.push_back(p.bt_channel >= 0
                          ? fmt::format("Bluetooth {} channel {}", p.bt_address, p.bt_channel)
                          : fmt::format("Bluetooth {}", p.bt_address));
    }
    switch (p.busy) {
      case io::PortBusy::kFree:
        facts.emplace_back("free");
        break;
      case io::PortBusy::kBusy:
        facts.push_back("busy: open by " + holders_text(p.holders));
        break;
      case io::PortBusy::kUnknown:
        facts.emplace_back("busy: unknown (run as root to see other users' processes)");
        break;
    }
    fmt::print("  {}  {}\n", p.path, fmt::join(facts, ", "));
    for (const auto& alias : p.by_id) fmt::print("      also {}\n", alias);
  }
  fmt::print("Use one with: ground tx --port PATH\n");
}

void setup(CLI::App& app, Context& ctx) {
  auto opts = std::make_shared<OutputArgs>();
  auto* cmd = app.add_subcommand(
      "ports",
      "List candidate serial devices (/dev/serial/by-id, ttyUSB, ttyACM, rfcomm) with their "
      "driver, USB ids and names, and whether a process holds them; opens none of them");
  add_output_options(*cmd, *opts, {});
  cmd->callback([opts, &ctx] {
    const io::PortScanRoots roots = io::port_scan_roots_from_env();
    const auto ports = io::list_ports(roots);
    if (opts->json) {
      fmt::print("{}\n", to_json(ports, roots).dump(2));
    } else {
      print_text(ports, roots);
    }
    ctx.exit_code = kExitOk;
  });
}

}  // namespace

GROUND_COMMAND("ports", setup);

}  // namespace ground::cli
