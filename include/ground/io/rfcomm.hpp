// Direct BlueZ RFCOMM client sockets (rfcomm://AA:BB:CC:DD:EE:FF[/CHANNEL]): the robot's
// Bluetooth serial adapter reached without `rfcomm bind` (deprecated in BlueZ 5) and without
// a /dev/rfcomm* node. Needs the kernel's bluetooth and rfcomm modules and a local adapter;
// no BlueZ headers or libraries (the few kernel ABI definitions are declared here).
//
// Errors: no Bluetooth in the kernel (socket() gives EAFNOSUPPORT / EPROTONOSUPPORT) ->
// "this kernel has no Bluetooth RFCOMM sockets ..."; connect errors name the address and
// channel (host down or out of range, refused: no service on that channel, timeout).
// The description is "rfcomm AA:BB:CC:DD:EE:FF/CH".
#pragma once

#include <sys/socket.h>

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>

#include "ground/io/asio.hpp"
#include "ground/io/link.hpp"

namespace ground::io {

// "AA:BB:CC:DD:EE:FF" (hex, either case) -> the six bytes in printed order (result[0] = 0xAA).
// nullopt for anything else (wrong length, separators, non-hex).
std::optional<std::array<std::uint8_t, 6>> parse_bdaddr(std::string_view text);

// The printed form, upper case: "AA:BB:CC:DD:EE:FF".
std::string format_bdaddr(const std::array<std::uint8_t, 6>& mac);

namespace detail {

// Kernel ABI (include/net/bluetooth/bluetooth.h, rfcomm.h), declared here because the
// BlueZ development headers may be absent.
constexpr int kAfBluetooth = 31;   // AF_BLUETOOTH
constexpr int kBtProtoRfcomm = 3;  // BTPROTO_RFCOMM

struct BdAddr {
  std::uint8_t b[6];  // little-endian: b[0] is the LAST octet of the printed form
};

struct SockaddrRc {
  sa_family_t rc_family;  // kAfBluetooth
  BdAddr rc_bdaddr;
  std::uint8_t rc_channel;  // 1..30
};
static_assert(sizeof(BdAddr) == 6 && sizeof(SockaddrRc) == 10,
              "must match the kernel's struct sockaddr_rc");

// The socket address for mac (printed order) and channel.
SockaddrRc make_sockaddr_rc(const std::array<std::uint8_t, 6>& mac, std::uint8_t channel);

}  // namespace detail

std::unique_ptr<Link> open_rfcomm(asio::io_context& io, const std::array<std::uint8_t, 6>& mac,
                                  std::uint8_t channel, const LinkOptions& options,
                                  std::error_code& ec, std::string& why);
void async_open_rfcomm(asio::io_context& io, const std::array<std::uint8_t, 6>& mac,
                       std::uint8_t channel, const LinkOptions& options, OpenHandler handler);

}  // namespace ground::io
