// Option values read by our own parsers, so every program words a bad value the same way:
// "--ticks: expected a count 0..100000000, got 'x'". CLI11's own conversions are not used for
// numbers: they accept hex and octal ("010" is 8), which none of our flags ever did.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

namespace posecast::cli {

// Adds `name` (an option, or a positional when it does not start with '-') taking one value;
// `parse` reads it into *out or refuses it, reported as "NAME: expected WHAT, got 'TEXT'"
// ("expected WHAT, got 'TEXT'" for a positional). *out keeps its value when the option is absent.
template <class T>
CLI::Option* AddValue(CLI::App& app, const std::string& name, T* out,
                      std::function<bool(const std::string&, T*)> parse, const std::string& what,
                      const std::string& description) {
  CLI::Option* option = app.add_option_function<std::string>(
      name,
      [name, out, parse, what](const std::string& text) {
        if (!parse(text, out)) {
          const std::string problem = "expected " + what + ", got '" + text + "'";
          // Options are named in the message; a positional's value speaks for itself.
          if (name.front() == '-') throw CLI::ValidationError(name, problem);
          throw CLI::ValidationError(problem);
        }
      },
      description);
  return option;
}

// An option whose presence matters: *out holds its text when given (even an empty one).
inline CLI::Option* AddText(CLI::App& app, const std::string& name, std::optional<std::string>* out,
                            const std::string& description) {
  return app.add_option_function<std::string>(
      name, [out](const std::string& text) { *out = text; }, description);
}

// A decimal integer in [min, max] (no sign, no hex, no spaces).
bool ParseCount(std::string_view text, int64_t min, int64_t max, int64_t* out);
// A finite decimal number (strtod syntax, the whole text).
bool ParseNumber(std::string_view text, double* out);

// AddValue for counts: "expected a count MIN..MAX".
template <class T>
CLI::Option* AddCount(CLI::App& app, const std::string& name, T* out, int64_t min, int64_t max,
                      const std::string& description) {
  return AddValue<T>(
             app, name, out,
             [min, max](const std::string& text, T* value) {
               int64_t v = 0;
               if (!ParseCount(text, min, max, &v)) return false;
               *value = static_cast<T>(v);
               return true;
             },
             "a count " + std::to_string(min) + ".." + std::to_string(max), description)
      ->type_name("N");
}

}  // namespace posecast::cli
