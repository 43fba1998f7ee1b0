// The emulator in real time on a byte link (`ground emu --pty | --port | --listen`): above both
// the emulator (ground_emu) and the transports (ground_io), which know nothing of each other.
//
// The emulated robot (firmware + plant) steps every millisecond in step with the monotonic
// clock: a Clocked on a wall-clock io::Executor, woken at each plant step and advanced to the
// clock's reading. Bytes from the link reach the robot through the scenario's uplink
// impairments, the robot's bytes leave through the downlink impairments. The link is normally a
// PacedLink, so bytes take their wire time at the baud rate. Clients may come and go, one at a
// time (serve() refuses a second while one is connected); while none is connected the robot's
// bytes go nowhere, like a UART's.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "ground/clocked.hpp"
#include "ground/emu/linked_robot.hpp"
#include "ground/emu/robot.hpp"
#include "ground/emu/scenario.hpp"
#include "ground/io/asio.hpp"
#include "ground/io/executor.hpp"
#include "ground/io/link.hpp"

namespace ground::emu_rt {

struct EmuServerStats {
  std::uint64_t steps = 0;       // plant steps
  std::uint64_t late_ticks = 0;  // wake-ups more than 5 ms late
  std::uint64_t skipped_ms = 0;  // virtual ms skipped after a stall longer than 2 s
  std::uint64_t rx_bytes = 0, tx_bytes = 0;
  std::uint64_t clients = 0;
  std::uint64_t refused = 0;  // clients refused while another was connected
};

class EmuServer : private Clocked {
 public:
  EmuServer(io::asio::io_context& io, const emu::Scenario& scenario);
  ~EmuServer() override;

  // Starts the plant clock.
  void start();
  // Serves a client link. While one is connected another is refused: closed at once, false
  // (counted in stats().refused). A client whose link failed (on_client_gone) is no longer
  // connected.
  bool serve(std::unique_ptr<io::Link> link);
  bool connected() const { return link_ != nullptr; }
  // Stops the clock and closes the link.
  void stop();
  // Called when the current client's link fails (EOF, reset): the server keeps running.
  std::function<void(std::error_code)> on_client_gone;
  // The robot's truth every 10 ms of emulated time.
  std::function<void(const emu::Truth&)> on_truth;
  // Every byte of the link as it is read from the client (from_ground) or written to it, with
  // the server's clock [µs] (the live view of `ground emu --view`).
  std::function<void(bool from_ground, Micros t, std::span<const std::uint8_t>)> on_link_bytes;

  const emu::EmuRobot& robot() const { return robot_; }
  const EmuServerStats& stats() const { return stats_; }

 private:
  // Clocked: the next plant step; advance_to(now) steps the plant up to now and writes what
  // reached the ground end of the downlink by then.
  Micros next_wakeup() const override { return running_ ? virtual_us_ : kNever; }
  void advance_to(Micros now) override;

  void read_loop();

  emu::EmuRobot robot_;
  emu::LinkedRobot linked_;
  io::Executor exec_;
  Micros virtual_us_ = 0;  // next plant step
  std::unique_ptr<io::Link> link_;
  std::uint64_t generation_ = 0;
  std::vector<std::uint8_t> rx_buf_;
  std::shared_ptr<bool> alive_;
  bool running_ = false;
  EmuServerStats stats_;
};

}  // namespace ground::emu_rt
