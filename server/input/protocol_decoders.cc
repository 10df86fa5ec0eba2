#include "server/input/protocol_decoders.h"

#include <algorithm>

namespace posecast::input {
namespace {

uint16_t Le16(std::span<const uint8_t> b, size_t at) {
  return static_cast<uint16_t>(b[at] | (b[at + 1] << 8));
}

void PushAxis(DecodedReport& out, std::string_view name, int64_t raw, int64_t min, int64_t max) {
  out.usages.push_back({name, 0, raw});
  out.axes.push_back({name, 0, NormaliseAxis(raw, min, max)});
}

void PushButtonWord(DecodedReport& out, uint32_t word, uint32_t bits) {
  out.button_first = 1;
  out.button_last = bits;
  for (uint32_t bit = 0; bit < bits; ++bit) {
    if ((word >> bit) & 1u) out.PressButton(bit + 1);
  }
}

constexpr size_t kProtocolUsages = 8;
constexpr size_t kProtocolButtons = 24;

void ReserveProtocol(DecodedReport& out) {
  out.usages.reserve(kProtocolUsages);
  out.axes.reserve(kProtocolUsages);
  out.buttons.reserve(kProtocolButtons);
}

}  // namespace

// --- Switch Pro -------------------------------------------------------------------------------

void SwitchProDecoder::Reserve(DecodedReport& out) const {
  ReserveProtocol(out);
  if (fallback_ != nullptr) fallback_->Reserve(out);
}

DecodeStatus SwitchProDecoder::Decode(std::span<const uint8_t> b, DecodedReport& out) const {
  out.Clear();
  if (b.empty()) return out.Fail("empty report");
  out.report_id = b[0];
  switch (b[0]) {
    case 0x30:
    case 0x21: {
      // Standard input header (dekuNukem bluetooth_hid_notes): 13 bytes up to the vibrator byte.
      if (b.size() < 13) {
        return out.Fail("truncated switch_pro report 0x%02x: %zu of 13 bytes", b[0], b.size());
      }
      const auto stick = [&](size_t at, std::string_view x, std::string_view y) {
        const int64_t vx = b[at] | ((b[at + 1] & 0x0f) << 8);
        const int64_t vy = (b[at + 1] >> 4) | (b[at + 2] << 4);
        PushAxis(out, x, vx, 0, 4095);
        PushAxis(out, y, vy, 0, 4095);
      };
      stick(6, "x", "y");
      stick(9, "z", "rz");
      // Bit 15 (byte 4 0x80) is "charging grip attached", a status rather than a button.
      PushButtonWord(out, (b[3] | (b[4] << 8) | (b[5] << 16)) & ~(1u << 15), 24);
      return DecodeStatus::kOk;
    }
    case 0x81:
      return out.NotInput("switch_pro USB reply 81 %02x", b.size() > 1 ? b[1] : 0);
    default:
      if (fallback_ != nullptr && fallback_->FindReport(b[0]) != nullptr) {
        return fallback_->Decode(b, out);
      }
      return out.Fail("unknown switch_pro report 0x%02x (%zu bytes)", b[0], b.size());
  }
}

// --- Xbox 360 ---------------------------------------------------------------------------------

void Xbox360Decoder::Reserve(DecodedReport& out) const { ReserveProtocol(out); }

DecodeStatus Xbox360Decoder::Decode(std::span<const uint8_t> b, DecodedReport& out) const {
  out.Clear();
  if (b.size() < 2) return out.Fail("xbox360 message of %zu bytes, need type and length", b.size());
  out.report_id = b[0];
  if (b[1] > b.size()) {
    return out.Fail("truncated xbox360 message 0x%02x: %zu of %u bytes", b[0], b.size(), b[1]);
  }
  switch (b[0]) {
    case 0x00: {
      if (b[1] != 0x14 || b.size() < 0x14) {
        return out.Fail("xbox360 input message with length 0x%02x, expected 0x14", b[1]);
      }
      PushAxis(out, "x", static_cast<int16_t>(Le16(b, 6)), -32768, 32767);
      PushAxis(out, "y", static_cast<int16_t>(Le16(b, 8)), -32768, 32767);
      PushAxis(out, "rx", static_cast<int16_t>(Le16(b, 10)), -32768, 32767);
      PushAxis(out, "ry", static_cast<int16_t>(Le16(b, 12)), -32768, 32767);
      PushAxis(out, "z", b[4], 0, 255);
      PushAxis(out, "rz", b[5], 0, 255);
      PushButtonWord(out, Le16(b, 2), 16);
      return DecodeStatus::kOk;
    }
    case 0x01:
    case 0x02:
    case 0x03:
    case 0x08:
      if (b[1] != 3 || b.size() < 3) {
        return out.Fail("xbox360 status message 0x%02x with length 0x%02x, expected 3", b[0], b[1]);
      }
      return b[0] == 0x01 ? out.NotInput("xbox360 LED status 0x%02x", b[2])
                          : out.NotInput("xbox360 status message 0x%02x", b[0]);
    default:
      return out.Fail("unknown xbox360 message type 0x%02x (%zu bytes)", b[0], b.size());
  }
}

// --- Xbox One GIP -----------------------------------------------------------------------------

void XboxOneGipDecoder::Reserve(DecodedReport& out) const { ReserveProtocol(out); }

DecodeStatus XboxOneGipDecoder::Decode(std::span<const uint8_t> b, DecodedReport& out) const {
  out.Clear();
  if (b.size() < 4) return out.Fail("GIP message of %zu bytes, header needs 4", b.size());
  out.report_id = b[0];
  const size_t length = b[3];
  if (4 + length > b.size()) {
    return out.Fail("truncated GIP message 0x%02x: payload %zu of %zu bytes", b[0], b.size() - 4,
                    length);
  }
  switch (b[0]) {
    case 0x20: {
      if (length < 14) return out.Fail("GIP input payload of %zu bytes, need 14", length);
      PushAxis(out, "x", static_cast<int16_t>(Le16(b, 10)), -32768, 32767);
      PushAxis(out, "y", static_cast<int16_t>(Le16(b, 12)), -32768, 32767);
      PushAxis(out, "rx", static_cast<int16_t>(Le16(b, 14)), -32768, 32767);
      PushAxis(out, "ry", static_cast<int16_t>(Le16(b, 16)), -32768, 32767);
      PushAxis(out, "z", Le16(b, 6) & 0x3ff, 0, 1023);
      PushAxis(out, "rz", Le16(b, 8) & 0x3ff, 0, 1023);
      PushButtonWord(out, Le16(b, 4), 16);
      return DecodeStatus::kOk;
    }
    case 0x07:
      if (length < 1) return out.Fail("GIP guide message without payload");
      out.usages.push_back({"system_main_menu", 0, b[4] & 1});
      return DecodeStatus::kOk;
    case 0x01:
      return out.NotInput("GIP ack");
    case 0x02:
      return out.NotInput("GIP announce (pad waits for the power-on packet)");
    case 0x03:
      return out.NotInput("GIP status / heartbeat");
    default:
      return out.Fail("unknown GIP message type 0x%02x (%zu bytes)", b[0], b.size());
  }
}

// --- Sessions ---------------------------------------------------------------------------------

Packet SwitchProUsbSession::Subcommand(uint8_t id, std::span<const uint8_t> args) {
  Packet packet(49, 0);
  packet[0] = 0x01;
  packet[1] = counter_;
  counter_ = static_cast<uint8_t>((counter_ + 1) & 0x0f);
  const uint8_t neutral_rumble[8] = {0x00, 0x01, 0x40, 0x40, 0x00, 0x01, 0x40, 0x40};
  std::copy(std::begin(neutral_rumble), std::end(neutral_rumble), packet.begin() + 2);
  packet[10] = id;
  const size_t n = std::min(args.size(), packet.size() - 11);
  std::copy(args.begin(), args.begin() + static_cast<std::ptrdiff_t>(n), packet.begin() + 11);
  return packet;
}

void SwitchProUsbSession::Send(std::vector<Packet>& out) {
  idle_reads_ = 0;
  switch (step_) {
    case Step::kStatus:
      out.push_back({0x80, 0x01});
      break;
    case Step::kHandshake:
      out.push_back({0x80, 0x02});
      break;
    case Step::kInputMode: {
      out.push_back({0x80, 0x04});
      const uint8_t full_mode[] = {0x30};
      out.push_back(Subcommand(0x03, full_mode));
      break;
    }
    case Step::kPlayerLed: {
      const uint8_t player1[] = {0x01};
      out.push_back(Subcommand(0x30, player1));
      break;
    }
    case Step::kStreaming:
      break;
  }
}

void SwitchProUsbSession::Start(std::vector<Packet>& out) {
  step_ = Step::kStatus;
  Send(out);
}

void SwitchProUsbSession::OnInput(std::span<const uint8_t> in, std::vector<Packet>& out) {
  if (in.size() < 2) return;
  if (step_ == Step::kStatus && in[0] == 0x81 && in[1] == 0x01) {
    step_ = Step::kHandshake;
    Send(out);
  } else if (step_ == Step::kHandshake && in[0] == 0x81 && in[1] == 0x02) {
    step_ = Step::kInputMode;
    Send(out);
  } else if (in[0] == 0x21 && in.size() > 14 && (in[13] & 0x80) != 0) {  // subcommand ACK
    if (step_ == Step::kInputMode && in[14] == 0x03) {
      step_ = Step::kPlayerLed;
      Send(out);
    } else if (step_ == Step::kPlayerLed && in[14] == 0x30) {
      step_ = Step::kStreaming;
    }
  } else if (in[0] == 0x30 && step_ != Step::kStreaming && step_ != Step::kStatus &&
             step_ != Step::kHandshake) {
    step_ = Step::kStreaming;  // already streaming full reports (e.g. after a reopen)
  }
}

void SwitchProUsbSession::OnIdle(std::vector<Packet>& out) {
  // About one second without the expected reply: send the step again.
  if (step_ != Step::kStreaming && ++idle_reads_ >= 20) Send(out);
}

Packet XboxOneGipSession::WithSequence(Packet packet) {
  sequence_ = static_cast<uint8_t>(sequence_ + 1);
  if (sequence_ == 0) sequence_ = 1;
  packet[2] = sequence_;
  return packet;
}

void XboxOneGipSession::Start(std::vector<Packet>& out) {
  // Packets as in Linux xpad.c xboxone_init_packets (see xbox_one_gip_usb.usbtrace.txt).
  out.push_back(WithSequence({0x05, 0x20, 0x00, 0x01, 0x00}));
  const bool hori = (vendor_id_ == 0x0e6f && product_id_ == 0x0165) ||
                    (vendor_id_ == 0x0f0d && product_id_ == 0x0067);
  if (hori) {
    out.push_back(WithSequence(
        {0x01, 0x20, 0x00, 0x09, 0x00, 0x04, 0x20, 0x3a, 0x00, 0x00, 0x00, 0x80, 0x00}));
  }
  const bool powera = vendor_id_ == 0x24c6 &&
                      (product_id_ == 0x541a || product_id_ == 0x542a || product_id_ == 0x543a);
  if (powera) {
    out.push_back(WithSequence(
        {0x09, 0x00, 0x00, 0x09, 0x00, 0x0f, 0x00, 0x00, 0x1d, 0x1d, 0xff, 0x00, 0x00}));
    out.push_back(WithSequence(
        {0x09, 0x00, 0x00, 0x09, 0x00, 0x0f, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00}));
  }
}

void XboxOneGipSession::OnInput(std::span<const uint8_t> in, std::vector<Packet>& out) {
  if (in.size() < 4) return;
  if (in[0] == 0x02) {  // announced again: it did not get (or lost) the power-on packet
    streaming_ = false;
    Start(out);
  } else if (in[0] == 0x20) {
    streaming_ = true;
  } else if (in[0] == 0x07 && in[1] == 0x30) {
    // Ack with the guide message's own sequence number, or the pad repeats it.
    out.push_back({0x01, 0x20, in[2], 0x09, 0x00, 0x07, 0x20, 0x02, 0x00, 0x00, 0x00, 0x00, 0x00});
  }
}

void Xbox360Session::Start(std::vector<Packet>& out) {
  out.push_back({0x01, 0x03, 0x06});  // LED: player 1 on
}

}  // namespace posecast::input
