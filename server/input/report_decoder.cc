#include "server/input/report_decoder.h"

#include <algorithm>
#include <cstdarg>
#include <cstdio>

namespace posecast::input {

void DecodedReport::Clear() {
  report_id = 0;
  usages.clear();
  axes.clear();
  hats.clear();
  buttons.clear();
  button_first = button_last = 0;
  message_[0] = '\0';
}

DecodeStatus DecodedReport::Fail(const char* format, ...) {
  va_list args;
  va_start(args, format);
  std::vsnprintf(message_.data(), message_.size(), format, args);
  va_end(args);
  return DecodeStatus::kError;
}

DecodeStatus DecodedReport::NotInput(const char* format, ...) {
  va_list args;
  va_start(args, format);
  std::vsnprintf(message_.data(), message_.size(), format, args);
  va_end(args);
  return DecodeStatus::kNotInput;
}

void DecodedReport::PressButton(uint32_t number) {
  const auto it = std::lower_bound(buttons.begin(), buttons.end(), number);
  if (it != buttons.end() && *it == number) return;
  buttons.insert(it, number);
}

}  // namespace posecast::input
