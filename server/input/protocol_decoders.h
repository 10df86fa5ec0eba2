// Decoders for pads whose HID descriptor lies (Nintendo Switch Pro) or that are not HID at all
// (Xbox 360 wired, Xbox One GIP over libusb), and the handshakes they need before they stream.
//
// Output in the common DecodedReport shape (also what `posecast hid replay --json` prints for
// *.usbtrace.txt files), chosen to read like HID:
//  * report_id = the message's first byte (0x30 / 0x21 Switch Pro, 0x00 Xbox 360 input,
//    0x20 / 0x07 GIP input / guide).
//  * usages = the values exactly as on the wire, under HID usage names:
//      Switch Pro: x, y = left stick, z, rz = right stick (as its own descriptor names them),
//                  12 bit 0..4095, uncalibrated; y grows upwards as sent.
//      Xbox 360 / GIP: x, y = left stick, rx, ry = right stick (int16, y up = positive as sent),
//                  z, rz = left / right trigger (0..255 on the 360, 0..1023 on GIP) — the axes
//                  Linux xpad reports them as. GIP guide message: system_main_menu 0/1.
//  * axes = those values normalised to -1..1 over their logical range, same rule as HID (no
//    inversion here: the pad mapping file inverts y where a protocol's up is positive).
//  * hats = {} (the d-pads of these protocols are buttons).
//  * buttons = bit positions of the button word as sent, counted from 1: button n is bit n-1 of
//      Switch Pro: bytes 3 | 4 << 8 | 5 << 16 (1 Y, 2 X, 3 B, 4 A, 5 SR, 6 SL, 7 R, 8 ZR,
//                  9 Minus, 10 Plus, 11 R-stick, 12 L-stick, 13 Home, 14 Capture (16, the grip
//                  status bit, is left out),
//                  17 Down, 18 Up, 19 Right, 20 Left, 21 SR, 22 SL, 23 L, 24 ZL)
//      Xbox 360:   bytes 2 | 3 << 8 (1 up, 2 down, 3 left, 4 right, 5 Start, 6 Back, 7 L3,
//                  8 R3, 9 LB, 10 RB, 11 Guide, 13 A, 14 B, 15 X, 16 Y)
//      GIP:        bytes 4 | 5 << 8 (1 sync, 3 Menu, 4 View, 5 A, 6 B, 7 X, 8 Y, 9 up, 10 down,
//                  11 left, 12 right, 13 LB, 14 RB, 15 L3, 16 R3)
//  * status / announce / handshake replies are kNotInput; unknown or short messages kError.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "server/input/hid_report_decoder.h"
#include "server/input/report_decoder.h"

namespace posecast::input {

class SwitchProDecoder final : public ReportDecoder {
 public:
  // `fallback` (optional) decodes report IDs other than 0x30 / 0x21 / 0x81 from the descriptor.
  explicit SwitchProDecoder(std::unique_ptr<HidReportDecoder> fallback = nullptr)
      : fallback_(std::move(fallback)) {}
  std::string_view protocol() const override { return "switch_pro"; }
  void Reserve(DecodedReport& out) const override;
  DecodeStatus Decode(std::span<const uint8_t> report, DecodedReport& out) const override;

 private:
  std::unique_ptr<HidReportDecoder> fallback_;
};

class Xbox360Decoder final : public ReportDecoder {
 public:
  std::string_view protocol() const override { return "xbox360"; }
  void Reserve(DecodedReport& out) const override;
  DecodeStatus Decode(std::span<const uint8_t> report, DecodedReport& out) const override;
};

class XboxOneGipDecoder final : public ReportDecoder {
 public:
  std::string_view protocol() const override { return "xbox_one_gip"; }
  void Reserve(DecodedReport& out) const override;
  DecodeStatus Decode(std::span<const uint8_t> report, DecodedReport& out) const override;
};

using Packet = std::vector<uint8_t>;

// Handshake / keep-alive logic run by a device's reading thread (never in the tick). The thread
// sends everything queued in `out` after each call.
class ProtocolSession {
 public:
  virtual ~ProtocolSession() = default;
  virtual void Start(std::vector<Packet>& out) = 0;
  virtual void OnInput(std::span<const uint8_t> in, std::vector<Packet>& out) = 0;
  // Called when a read timed out (about every 50 ms without data): resend a lost step.
  virtual void OnIdle(std::vector<Packet>& out) = 0;
  virtual bool streaming() const = 0;
};

// Switch Pro over USB hidraw: 80 01 -> 81 01, 80 02 -> 81 02, 80 04 (no USB timeout), then
// subcommand 0x03 0x30 (full input reports) and 0x30 0x01 (player 1 LED). hid_write() format:
// report ID first.
class SwitchProUsbSession final : public ProtocolSession {
 public:
  void Start(std::vector<Packet>& out) override;
  void OnInput(std::span<const uint8_t> in, std::vector<Packet>& out) override;
  void OnIdle(std::vector<Packet>& out) override;
  bool streaming() const override { return step_ == Step::kStreaming; }

  // Output report 0x01: counter, neutral rumble, subcommand and its arguments, 49 bytes.
  Packet Subcommand(uint8_t id, std::span<const uint8_t> args);

 private:
  enum class Step { kStatus, kHandshake, kInputMode, kPlayerLed, kStreaming };
  void Send(std::vector<Packet>& out);
  Step step_ = Step::kStatus;
  uint8_t counter_ = 0;
  int idle_reads_ = 0;
};

// Xbox One GIP: power-on packet 05 20 ss 01 00 at start and whenever the pad announces itself
// again, the extra init packets some third-party pads need, acks for guide messages flagged 0x30.
class XboxOneGipSession final : public ProtocolSession {
 public:
  XboxOneGipSession(uint16_t vendor_id, uint16_t product_id)
      : vendor_id_(vendor_id), product_id_(product_id) {}
  void Start(std::vector<Packet>& out) override;
  void OnInput(std::span<const uint8_t> in, std::vector<Packet>& out) override;
  void OnIdle(std::vector<Packet>&) override {}
  bool streaming() const override { return streaming_; }

 private:
  Packet WithSequence(Packet packet);
  uint16_t vendor_id_, product_id_;
  uint8_t sequence_ = 0;
  bool streaming_ = false;
};

// Xbox 360 wired: set the player-1 LED; input streams without a handshake.
class Xbox360Session final : public ProtocolSession {
 public:
  void Start(std::vector<Packet>& out) override;
  void OnInput(std::span<const uint8_t>, std::vector<Packet>&) override { streaming_ = true; }
  void OnIdle(std::vector<Packet>&) override {}
  bool streaming() const override { return streaming_; }

 private:
  bool streaming_ = false;
};

}  // namespace posecast::input
