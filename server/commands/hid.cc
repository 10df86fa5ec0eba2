// `posecast hid replay|list|monitor`: offline decoding of recorded controllers, and a look at
// the live devices through the same input library the daemon uses.
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <initializer_list>
#include <memory>
#include <string>
#include <thread>

#include "client/cli/values.h"
#include "server/commands/commands.h"
#include "server/input/hid_descriptor.h"
#include "server/input/input_hub.h"
#include "server/input/pad_mapping.h"
#include "server/input/recordings.h"
#include "server/input/replay_track.h"

namespace posecast::cli {
namespace {

using namespace posecast::input;

// Appends without `"literal" + std::string` (GCC 12 -Wrestrict false positive, bug 105329).
std::string Join(std::initializer_list<std::string_view> parts) {
  std::string out;
  for (const std::string_view p : parts) out.append(p);
  return out;
}

struct ReplayOptions {
  std::string file, descriptor, protocol;
  bool json = false, realtime = false;
};

int Replay(const ReplayOptions& o) {
  const std::string& file = o.file;
  const bool json = o.json, realtime = o.realtime;
  ReplayTrack track;
  std::string error;
  if (!LoadReplayTrack(file, o.descriptor, o.protocol, track, error)) {
    std::fprintf(stderr, "posecast hid replay: %s\n", error.c_str());
    return 1;
  }
  for (const std::string& w : track.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  std::unique_ptr<ReportDecoder> decoder;
  std::string decoder_error;
  if (track.device.protocol != DeviceProtocol::kHid || track.has_descriptor ||
      IsSwitchPro(track.device.vendor_id, track.device.product_id)) {
    decoder = MakeDecoder(track.device, track.descriptor, decoder_error);
  } else {
    decoder_error = "no report descriptor (pass --descriptor F for *.events files)";
  }
  if (decoder == nullptr) {
    std::fprintf(stderr, "warning: %s: cannot decode: %s\n", file.c_str(), decoder_error.c_str());
  } else if (const auto* hid = dynamic_cast<const HidReportDecoder*>(decoder.get())) {
    for (const std::string& w : hid->warnings()) std::fprintf(stderr, "warning: %s\n", w.c_str());
  }
  DecodedReport report;
  if (decoder != nullptr) decoder->Reserve(report);
  const auto start = std::chrono::steady_clock::now();
  std::optional<double> first_time;
  for (const ReplayMessage& m : track.messages) {
    if (realtime && m.time) {
      if (!first_time) first_time = m.time;
      const auto due = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                   std::chrono::duration<double>(*m.time - *first_time));
      std::this_thread::sleep_until(due);  // times going backwards: no wait
    }
    DecodeStatus status;
    if (decoder == nullptr) {
      report.Clear();
      status = report.Fail("%s", decoder_error.c_str());
    } else {
      status = decoder->Decode(m.bytes, report);
    }
    if (status == DecodeStatus::kNotInput) {
      std::fprintf(stderr, "line %d: %s (no input, skipped)\n", m.line,
                   std::string(report.message()).c_str());
      continue;
    }
    if (status == DecodeStatus::kError) {
      std::fprintf(stderr, "warning: line %d: %s\n", m.line, std::string(report.message()).c_str());
    }
    const std::string line =
        json ? FormatReportJson(m, status, report) : FormatReportText(m, status, report);
    std::fprintf(stdout, "%s\n", line.c_str());
    if (realtime) std::fflush(stdout);
  }
  return 0;
}

std::vector<std::unique_ptr<DeviceSource>> RealSources() {
  std::vector<std::unique_ptr<DeviceSource>> sources;
  std::string error;
  if (auto hid = MakeHidapiSource(error)) {
    sources.push_back(std::move(hid));
  } else {
    std::fprintf(stderr, "warning: hidapi unavailable: %s\n", error.c_str());
  }
  error.clear();
  if (auto usb = MakeLibusbSource(error)) {
    sources.push_back(std::move(usb));
  } else {
    std::fprintf(stderr, "warning: libusb unavailable: %s\n", error.c_str());
  }
  return sources;
}

int List(bool json) {
  int count = 0;
  for (auto& source : RealSources()) {
    for (const DeviceInfo& d : source->Enumerate()) {
      ++count;
      std::string decoder = std::string(ProtocolName(d.protocol));
      std::string reports;
      if (d.protocol == DeviceProtocol::kHid) {
        std::string error;
        std::unique_ptr<DeviceConnection> c = source->Open(d, error);
        if (c == nullptr) {
          reports = Join({"cannot open: ", error});
        } else {
          std::unique_ptr<ReportDecoder> dec = MakeDecoder(d, c->descriptor(), error);
          if (dec == nullptr) {
            reports = Join({"descriptor: ", error});
          } else {
            decoder = std::string(dec->protocol());
            if (const auto* hid = dynamic_cast<const HidReportDecoder*>(dec.get())) {
              for (const auto& r : hid->reports()) {
                reports = Join({reports, reports.empty() ? "" : ",", std::to_string(r.id), ":",
                                std::to_string(r.wire_bytes), "B"});
              }
            }
          }
        }
      }
      if (json) {
        std::printf(
            "{\"path\":\"%s\",\"vid\":\"%04x\",\"pid\":\"%04x\",\"bus\":\"%s\",\"backend\":\"%s\","
            "\"decoder\":\"%s\",\"serial\":\"%s\",\"product\":\"%s\"}\n",
            d.path.c_str(), d.vendor_id, d.product_id, std::string(BusName(d.bus)).c_str(),
            d.backend.c_str(), decoder.c_str(), d.serial.c_str(), d.product.c_str());
      } else {
        std::printf("%-16s %04x:%04x %-9s %-6s %-12s serial=%s \"%s %s\" reports=[%s]\n",
                    d.path.c_str(), d.vendor_id, d.product_id, std::string(BusName(d.bus)).c_str(),
                    d.backend.c_str(), decoder.c_str(), d.serial.c_str(), d.manufacturer.c_str(),
                    d.product.c_str(), reports.c_str());
      }
    }
  }
  if (count == 0) std::fprintf(stderr, "no game controllers found\n");
  return 0;
}

volatile std::sig_atomic_t g_interrupted = 0;

struct MonitorOptions {
  std::string selector;
  std::string pads_file = DefaultPadsFile();
  double seconds = 0;
};

int Monitor(const CommandLine& cl, const CLI::App& command, const MonitorOptions& o) {
  const std::string& selector_text = o.selector;
  const std::string& pads_file = o.pads_file;
  const double seconds = o.seconds;
  DeviceSelector selector;
  std::string error;
  if (!DeviceSelector::Parse(selector_text, selector, error)) return cl.Fail(command, error);
  PadMappingSet mappings;
  if (!LoadPadMappings(pads_file, mappings, error)) {
    std::fprintf(stderr, "warning: %s (standard pad disabled)\n", error.c_str());
  }
  HubOptions options;
  options.mappings = &mappings;
  InputHub hub(RealSources(), options);
  const int slot = hub.AddSlot(selector);
  std::signal(SIGINT, [](int) { g_interrupted = 1; });
  hub.Start();
  std::fprintf(stderr, "monitoring %s (Ctrl-C to stop)\n", selector.ToString().c_str());
  const auto start = std::chrono::steady_clock::now();
  PadSnapshot snapshot;
  uint64_t shown_reports = ~0ull, shown_generation = ~0ull;
  bool was_connected = false;
  while (!g_interrupted) {
    if (seconds > 0 &&
        std::chrono::steady_clock::now() - start > std::chrono::duration<double>(seconds)) {
      break;
    }
    hub.Latest(slot, snapshot);
    if (snapshot.connected != was_connected) {
      std::printf("%s %s\n", snapshot.connected ? "connected" : "disconnected",
                  hub.SlotDevice(slot).c_str());
      was_connected = snapshot.connected;
    }
    if (snapshot.connected &&
        (snapshot.reports != shown_reports || snapshot.generation != shown_generation)) {
      shown_reports = snapshot.reports;
      shown_generation = snapshot.generation;
      std::string line;
      char buffer[64];
      for (size_t a = 0; a < kPadAxisCount; ++a) {
        std::snprintf(buffer, sizeof buffer, "%s=%+.2f ", std::string(PadAxisName(a)).c_str(),
                      snapshot.pad.axes[a]);
        line += buffer;
      }
      line += "pressed=[";
      for (size_t b = 0; b < kPadButtonCount; ++b) {
        if ((snapshot.pad.buttons >> b) & 1u) line = Join({line, PadButtonName(b), " "});
      }
      line += "] raw:";
      for (size_t r = 0; r < snapshot.raw_count; ++r) {
        line = Join({line, " ", snapshot.raw[r].name, "=", std::to_string(snapshot.raw[r].raw)});
      }
      std::printf("%s\n", line.c_str());
      std::fflush(stdout);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(16));
  }
  hub.Stop();
  return 0;
}

}  // namespace

void AddHid(CommandLine& cl, CLI::App& parent) {
  CLI::App& hid = cl.Add(
      parent, "hid", "game controllers: decode recordings, list and watch devices",
      Usage{
          "posecast hid",
          "usage: posecast hid replay FILE [--descriptor F] [--json] [--realtime] [--protocol P]\n"
          "       posecast hid list [--json]\n"
          "       posecast hid monitor [SELECTOR] [--seconds N] [--pads FILE]"});

  auto replay = std::make_shared<ReplayOptions>();
  CLI::App& replay_cmd = cl.Add(
      hid, "replay", "decodes a recorded controller, one line per input report",
      Usage{
          "posecast hid replay",
          "usage: posecast hid replay FILE [--descriptor F] [--json] [--realtime] [--protocol P]"},
      [replay] { return Replay(*replay); });
  replay_cmd
      .add_option("FILE", replay->file, "*.hidrecord, *.events (with --descriptor), *.usbtrace.txt")
      ->required()
      ->type_name("");
  replay_cmd
      .add_option("--descriptor", replay->descriptor, "report descriptor (.desc.hex) for *.events")
      ->type_name("F");
  replay_cmd.add_flag("--json", replay->json, "one JSON object per report");
  replay_cmd.add_flag("--realtime", replay->realtime, "paced by the recording's timestamps");
  replay_cmd
      .add_option("--protocol", replay->protocol,
                  "usbtrace protocol: xbox360, xbox_one_gip, switch_pro (detected when omitted)")
      ->type_name("P");

  auto json = std::make_shared<bool>(false);
  CLI::App& list_cmd =
      cl.Add(hid, "list", "lists the game controllers attached (hidapi and libusb)",
             Usage{"posecast hid list", "usage: posecast hid list [--json]"},
             [json] { return List(*json); });
  list_cmd.add_flag("--json", *json, "one JSON object per device");

  auto monitor = std::make_shared<MonitorOptions>();
  CLI::App& monitor_cmd =
      cl.Add(hid, "monitor", "prints a live controller's decoded state as it changes",
             Usage{"posecast hid monitor",
                   "usage: posecast hid monitor [SELECTOR] [--seconds N] [--pads FILE]"},
             [&cl, monitor] { return Monitor(cl, cl.selected(), *monitor); });
  monitor_cmd
      .add_option("SELECTOR", monitor->selector,
                  "VID:PID[:SERIAL], serial=S, path=P (default: the first game controller)")
      ->type_name("");
  AddValue<double>(
      monitor_cmd, "--seconds", &monitor->seconds,
      [](const std::string& text, double* out) { return ParseNumber(text, out) && *out >= 0; },
      "a number of seconds >= 0", "stop after N seconds (default: until Ctrl-C)")
      ->type_name("N");
  monitor_cmd
      .add_option("--pads", monitor->pads_file, "pad mappings (default: server/input/pads.toml)")
      ->type_name("FILE");
}

}  // namespace posecast::cli
