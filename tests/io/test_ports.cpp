// Port discovery: a fake /dev + /sys + /proc tree shaped like the kernel's, and the real one.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "ground/io/ports.hpp"
#include "ground/io/pty.hpp"

namespace ground::io {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;

void write_file(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text << "\n";
}

void symlink_to(const fs::path& target, const fs::path& link) {
  fs::create_directories(link.parent_path());
  fs::create_symlink(target, link);
}

struct FakeTree : ::testing::Test {
  void SetUp() override {
    root = fs::temp_directory_path() / ("ground_ports_" + std::to_string(getpid()));
    fs::remove_all(root);
    roots = {(root / "dev").string(), (root / "sys").string(), (root / "proc").string()};
    const fs::path dev = root / "dev";
    const fs::path sys = root / "sys";
    // Device nodes (plain files stand in for character devices).
    for (const char* n : {"ttyUSB0", "ttyACM3", "rfcomm0", "ttyS0", "ttyUSBx", "tty"}) {
      write_file(dev / n, "");
    }
    // udev's by-id link, relative as udev makes it.
    symlink_to("../../ttyUSB0", dev / "serial/by-id/usb-FTDI_FT232R_USB_UART_A50285BI-if00-port0");
    symlink_to("../../ttyUSB9", dev / "serial/by-id/usb-gone-if00-port0");  // dangling

    // sysfs for an FTDI adapter: tty -> usb-serial port -> interface -> USB device.
    const fs::path usbdev = sys / "devices/pci0000:00/0000:00:14.0/usb1/1-2";
    write_file(usbdev / "idVendor", "0403");
    write_file(usbdev / "idProduct", "6001");
    write_file(usbdev / "manufacturer", "FTDI");
    write_file(usbdev / "product", "FT232R USB UART");
    write_file(usbdev / "serial", "A50285BI");
    const fs::path port = usbdev / "1-2:1.0/ttyUSB0";
    fs::create_directories(port / "tty/ttyUSB0");
    fs::create_directories(sys / "bus/usb-serial/drivers/ftdi_sio");
    symlink_to("../../../../../../../bus/usb-serial/drivers/ftdi_sio", port / "driver");
    symlink_to("../../devices/pci0000:00/0000:00:14.0/usb1/1-2/1-2:1.0/ttyUSB0/tty/ttyUSB0",
               sys / "class/tty/ttyUSB0");
    symlink_to("../../../ttyUSB0", port / "tty/ttyUSB0/device");

    // A CDC-ACM board: the tty's device is the interface, its driver cdc_acm.
    const fs::path acm = sys / "devices/pci0000:00/0000:00:14.0/usb1/1-3";
    write_file(acm / "idVendor", "2341");
    write_file(acm / "idProduct", "0043");
    write_file(acm / "product", "Arduino Uno");
    fs::create_directories(acm / "1-3:1.0/tty/ttyACM3");
    fs::create_directories(sys / "bus/usb/drivers/cdc_acm");
    symlink_to("../../../../../../bus/usb/drivers/cdc_acm", acm / "1-3:1.0/driver");
    symlink_to("../../devices/pci0000:00/0000:00:14.0/usb1/1-3/1-3:1.0/tty/ttyACM3",
               sys / "class/tty/ttyACM3");
    symlink_to("../../../1-3:1.0", acm / "1-3:1.0/tty/ttyACM3/device");

    // A bound RFCOMM tty: virtual, with its binding as attributes.
    write_file(sys / "devices/virtual/tty/rfcomm0/address", "00:11:22:33:44:55");
    write_file(sys / "devices/virtual/tty/rfcomm0/channel", "1");
    symlink_to("../../devices/virtual/tty/rfcomm0", sys / "class/tty/rfcomm0");

    // Process 4242 (minicom) holds ttyUSB0; process 77 holds nothing of interest.
    symlink_to(dev / "ttyUSB0", root / "proc/4242/fd/3");
    write_file(root / "proc/4242/comm", "minicom");
    symlink_to(dev / "tty", root / "proc/77/fd/0");
    write_file(root / "proc/77/comm", "bash");
    fs::create_directories(root / "proc/self");  // not a pid: ignored
  }
  void TearDown() override { fs::remove_all(root); }

  fs::path root;
  PortScanRoots roots;
};

TEST_F(FakeTree, ListsCandidatesWithSysfsFacts) {
  const auto ports = list_ports(roots);
  ASSERT_EQ(ports.size(), 3u);  // rfcomm0, ttyACM3, ttyUSB0; not ttyS0, ttyUSBx, tty
  const fs::path dev = root / "dev";

  const PortInfo& rf = ports[0];
  EXPECT_EQ(rf.path, (dev / "rfcomm0").string());
  EXPECT_EQ(rf.bt_address, "00:11:22:33:44:55");
  EXPECT_EQ(rf.bt_channel, 1);
  EXPECT_FALSE(rf.usb);
  EXPECT_EQ(rf.busy, PortBusy::kFree);

  const PortInfo& acm = ports[1];
  EXPECT_EQ(acm.name, "ttyACM3");
  EXPECT_EQ(acm.driver, "cdc_acm");
  ASSERT_TRUE(acm.usb);
  EXPECT_EQ(acm.usb->vendor_id, "2341");
  EXPECT_EQ(acm.usb->product_id, "0043");
  EXPECT_EQ(acm.usb->product, "Arduino Uno");
  EXPECT_EQ(acm.usb->manufacturer, "");
  EXPECT_TRUE(acm.by_id.empty());

  const PortInfo& usb = ports[2];
  EXPECT_EQ(usb.path, (dev / "ttyUSB0").string());
  EXPECT_EQ(usb.driver, "ftdi_sio");
  ASSERT_TRUE(usb.usb);
  EXPECT_EQ(usb.usb->vendor_id, "0403");
  EXPECT_EQ(usb.usb->product_id, "6001");
  EXPECT_EQ(usb.usb->manufacturer, "FTDI");
  EXPECT_EQ(usb.usb->product, "FT232R USB UART");
  EXPECT_EQ(usb.usb->serial, "A50285BI");
  EXPECT_THAT(
      usb.by_id,
      ElementsAre((dev / "serial/by-id/usb-FTDI_FT232R_USB_UART_A50285BI-if00-port0").string()));
  EXPECT_EQ(usb.busy, PortBusy::kBusy);
  ASSERT_EQ(usb.holders.size(), 1u);
  EXPECT_EQ(usb.holders[0].pid, 4242);
  EXPECT_EQ(usb.holders[0].command, "minicom");
}

TEST_F(FakeTree, EmptyTreeListsNothing) {
  PortScanRoots empty{(root / "nothing/dev").string(), (root / "nothing/sys").string(),
                      (root / "nothing/proc").string()};
  EXPECT_TRUE(list_ports(empty).empty());
  EXPECT_EQ(port_search_description(empty), (root / "nothing/dev/serial/by-id").string() + "/*, " +
                                                (root / "nothing/dev/ttyUSB").string() + "*, " +
                                                (root / "nothing/dev/ttyACM").string() + "*, " +
                                                (root / "nothing/dev/rfcomm").string() + "*");
}

TEST(Ports, RealMachineDoesNotThrow) {
  EXPECT_NO_THROW(list_ports());
  EXPECT_EQ(port_search_description(),
            "/dev/serial/by-id/*, /dev/ttyUSB*, /dev/ttyACM*, /dev/rfcomm*");
}

TEST(Ports, FindHoldersSeesThisProcessHoldingAPty) {
  std::error_code ec;
  PtyPair pair = open_pty_pair(ec);  // holds the slave open
  ASSERT_FALSE(ec);
  const HolderScan scan = find_holders(pair.slave_path);
  bool me = false;
  for (const auto& h : scan.holders) me = me || h.pid == static_cast<int>(getpid());
  EXPECT_TRUE(me);
}

}  // namespace
}  // namespace ground::io
