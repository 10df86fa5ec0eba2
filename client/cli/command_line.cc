#include "client/cli/command_line.h"

#include <algorithm>
#include <cstdio>
#include <memory>
#include <utility>

namespace posecast::cli {

namespace {

constexpr size_t kOptionColumn = 24;

std::string Quoted(const std::vector<std::string>& words) {
  std::string out;
  for (const std::string& w : words) out += (out.empty() ? "'" : " '") + w + "'";
  return out;
}

// "usage: posecast inspect FILE|default" -> "  posecast inspect FILE|default", per line;
// continuation lines keep their indentation relative to the first.
std::string CommandLines(const std::string& synopsis) {
  constexpr std::string_view kPrefix = "usage: ";
  std::string out;
  size_t start = 0;
  while (start < synopsis.size()) {
    size_t end = synopsis.find('\n', start);
    if (end == std::string::npos) end = synopsis.size();
    std::string line = synopsis.substr(start, end - start);
    const size_t indent = std::min(line.find_first_not_of(' '), kPrefix.size());
    line.erase(0, line.rfind(kPrefix, 0) == 0 ? kPrefix.size() : indent);
    if (!line.empty()) out += "  " + line + "\n";
    start = end + 1;
  }
  return out;
}

// CLI11's wording where it is not ours to keep.
std::string Problem(const CLI::ParseError& e) {
  std::string what = e.what();
  constexpr std::string_view kOverride = " was given a disallowed flag override";
  if (what.size() > kOverride.size() &&
      what.compare(what.size() - kOverride.size(), kOverride.size(), kOverride) == 0) {
    return "--" + what.substr(0, what.size() - kOverride.size()) + " takes no value";
  }
  return what;
}

std::string WithNewline(std::string text) {
  if (!text.empty() && text.back() != '\n') text.push_back('\n');
  return text;
}

}  // namespace

// app.help() (and so anything CLI11 prints as help) goes through CommandLine::Help.
class HelpFormatter : public CLI::Formatter {
 public:
  explicit HelpFormatter(const CommandLine* owner) : owner_(owner) { column_width(kOptionColumn); }
  std::string make_help(const CLI::App* app, std::string, CLI::AppFormatMode) const override {
    return owner_->Help(*app);
  }

 private:
  const CommandLine* owner_;
};

CommandLine::CommandLine(std::string name, std::string description, Usage usage, Action action)
    : app_(std::move(description), std::move(name)) {
  // A repeated option keeps its last value; a flag takes no value (--json=1 is an error).
  app_.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  app_.option_defaults()->disable_flag_override();
  app_.formatter(std::make_shared<HelpFormatter>(this));  // subcommands inherit it
  commands_[&app_] = Command{std::move(usage), std::move(action)};
}

CLI::App& CommandLine::Add(CLI::App& parent, std::string name, std::string description, Usage usage,
                           Action action) {
  // At most one subcommand per level: CLI11 then never takes a later argument that spells a
  // command's name as that command, at this level or above.
  parent.require_subcommand(0, 1);
  CLI::App* sub = parent.add_subcommand(std::move(name), std::move(description));
  commands_[sub] = Command{std::move(usage), std::move(action)};
  return *sub;
}

const CommandLine::Command& CommandLine::command(const CLI::App& app) const {
  const auto it = commands_.find(&app);
  return it != commands_.end() ? it->second : commands_.at(&app_);
}

const CLI::App& CommandLine::selected() const {
  const CLI::App* app = &app_;
  while (!app->get_subcommands().empty()) app = app->get_subcommands().front();
  return *app;
}

int CommandLine::Fail(const CLI::App& app, std::string_view problem) const {
  const Usage& usage = command(app).usage;
  std::fprintf(stderr, "%s: %.*s\n%s", usage.label.c_str(), static_cast<int>(problem.size()),
               problem.data(), WithNewline(usage.synopsis).c_str());
  return usage.status;
}

std::string CommandLine::Help(const CLI::App& app) const {
  std::string out = WithNewline(command(app).usage.synopsis);
  if (!app.get_description().empty()) out += "\n" + WithNewline(app.get_description());
  CLI::Formatter options;
  options.column_width(kOptionColumn);
  const std::string listed =
      options.make_positionals(&app) + options.make_groups(&app, CLI::AppFormatMode::Normal);
  if (!listed.empty()) out += listed;
  const std::vector<const CLI::App*> subs =
      app.get_subcommands([](const CLI::App* s) { return !s->get_group().empty(); });
  if (!subs.empty()) {
    out += "\nCommands:\n";
    for (const CLI::App* s : subs) out += CommandLines(command(*s).usage.synopsis);
  }
  if (!app.get_footer().empty()) out += "\n" + WithNewline(app.get_footer());
  return out;
}

int CommandLine::Run(int argc, const char* const* argv) {
  try {
    app_.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(Help(selected()).c_str(), stdout);
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::fputs(Help(selected()).c_str(), stdout);
    return 0;
  } catch (const CLI::ParseError& e) {
    // Arguments nobody expected are the first thing to say, even when CLI11 stopped at a
    // requirement they left unmet (`hid replay --bogus`: no FILE).
    const CLI::App* at = nullptr;
    for (const CLI::App* a = &app_;; a = a->get_subcommands().front()) {
      if (a->remaining_size() > 0) at = a;
      if (a->get_subcommands().empty()) break;
    }
    if (at == nullptr) return Fail(selected(), Problem(e));
    const std::vector<std::string> extra = at->remaining();
    const bool has_commands = !at->get_subcommands({}).empty();
    const char* what = !has_commands                 ? "unexpected argument"
                       : at->get_parent() == nullptr ? "unknown command"
                                                     : "unknown subcommand";
    return Fail(*at, std::string(what) + (extra.size() > 1 ? "s " : " ") + Quoted(extra));
  }
  const CLI::App& app = selected();
  const Command& c = command(app);
  if (!c.action) {
    std::string names;
    for (const CLI::App* s :
         app.get_subcommands([](const CLI::App* s) { return !s->get_group().empty(); })) {
      names += (names.empty() ? "" : ", ") + s->get_name();
    }
    return Fail(app, "expected a command: " + names);
  }
  return c.action();
}

}  // namespace posecast::cli
