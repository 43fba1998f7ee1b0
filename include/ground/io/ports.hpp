// Discovery of candidate serial devices for `ground ports`, from /dev, sysfs and /proc,
// without opening any device (opening a USB serial port toggles DTR, which resets many
// boards).
//
// Looked at: /dev/serial/by-id/* (each symlink resolved to its device), /dev/ttyUSB*,
// /dev/ttyACM*, /dev/rfcomm*. For each device, from /sys/class/tty/NAME: the kernel driver
// (device/driver), and for USB devices the nearest ancestor with idVendor: vendor:product,
// manufacturer, product and serial strings; for RFCOMM ttys the bound address and channel.
// Busy: processes holding the device open, found through /proc/PID/fd.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace ground::io {

struct ProcessRef {
  int pid = 0;
  std::string command;  // /proc/PID/comm
};

struct HolderScan {
  std::vector<ProcessRef> holders;
  bool complete = true;  // false when some process's fds could not be read (not root)
};

// The processes that have device_path (or any other name of the same device) open.
HolderScan find_holders(const std::string& device_path, const std::string& proc_root = "/proc");

struct UsbInfo {
  std::string vendor_id;   // 4 hex digits, e.g. "0403"
  std::string product_id;  // e.g. "6001"
  std::string manufacturer;
  std::string product;
  std::string serial;
};

enum class PortBusy { kFree, kBusy, kUnknown };

struct PortInfo {
  std::string path;                // /dev/ttyUSB0
  std::string name;                // ttyUSB0
  std::vector<std::string> by_id;  // /dev/serial/by-id/... names resolving to path
  std::string driver;              // e.g. ftdi_sio, cp210x, cdc_acm; "" when unknown
  std::optional<UsbInfo> usb;
  std::string bt_address;  // rfcomm: bound remote address, "" when unknown
  int bt_channel = -1;     // rfcomm: bound channel, -1 when unknown
  PortBusy busy = PortBusy::kUnknown;
  std::vector<ProcessRef> holders;
};

// Where to look; tests point these at a fake tree.
struct PortScanRoots {
  std::string dev = "/dev";
  std::string sys = "/sys";
  std::string proc = "/proc";
};

// The roots `ground ports` and `--port auto` scan: DIR/dev, DIR/sys and DIR/proc when the
// environment variable GROUND_PORTS_ROOT=DIR is set and not empty (a /dev-like tree of
// symlinks to real devices: the tests' none / one / several candidates, or a container whose
// devices are mounted elsewhere), the system's otherwise.
PortScanRoots port_scan_roots_from_env();

// The candidate devices, sorted by path, each listed once. Never throws for missing or
// unreadable entries: what cannot be read is left empty.
std::vector<PortInfo> list_ports(const PortScanRoots& roots = {});

// The patterns list_ports looks at, for messages: "/dev/serial/by-id/*, /dev/ttyUSB*, ...".
std::string port_search_description(const PortScanRoots& roots = {});

// `--port auto`: the path of the one port in `ports` (list_ports' answer).
// @throws ConfigError when there is none ("no serial port found (looked at ...); ...") or
// several ("2 serial ports found, name one:" and a line for each), so that the user names one.
std::string auto_port(const std::vector<PortInfo>& ports, const PortScanRoots& roots = {});

}  // namespace ground::io
