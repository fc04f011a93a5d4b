// What the CLI11 definitions of voxelize's and voxelize-load's flags share: value checks that
// answer in the tools' words, the left-to-right reading of argv, the usage-error text and the
// grouped --help layout. CLI11 does the parsing; nothing here reads argv.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

namespace voxel::client {

// Value checks. On a bad value each answers `need`, which CLI11 prefixes with the flag's long
// name: "--jobs: needs an integer in 1..256". Add them with Option::transform (some rewrite the
// value before CLI11 converts it; Option::check would discard that).

// Decimal digits only, in min..max (max < UINT64_MAX: CLI11 reads any larger number as that).
// Leading zeros are dropped, so that CLI11 (which reads "010" as octal and "0x10" as hex, and
// takes " 12", "+12" and "-1") reads the value in base 10.
CLI::Validator UnsignedIn(uint64_t min, uint64_t max, std::string need);
// A finite number in min..max, inclusive, as CLI11 reads it ("12x", "inf", "nan", "1e999" are
// refused). For "> 0" give min = std::numeric_limits<double>::denorm_min().
CLI::Validator FiniteIn(double min, double max, std::string need);
// "10s", "250ms", "5m", "1h", or plain seconds ("2.5"); > 0 and at most 1e9 seconds. Rewritten
// to whole milliseconds, rounded up, for an integer option.
CLI::Validator DurationMs(std::string need);
// Any text but "".
CLI::Validator NonEmpty(std::string need);
// What `accepts` takes.
CLI::Validator Accepts(std::function<bool(const std::string&)> accepts, std::string need);
// "a,b,c", each item passing `item` (which may rewrite it); an empty item ("a,,b", "a,", "")
// is given to `item` too, so it is refused unless `item` takes "".
CLI::Validator CommaList(CLI::Validator item);
// The items of a comma list, empty ones kept: "a,,b" -> {"a", "", "b"}; "" -> {""}.
std::vector<std::string> CommaItems(const std::string& text);

// A flag whose value is any text but "", given to `take`. Given no value ("--out-dir=", or
// before another flag, or last) or "", it is a usage error naming what it needs ("--out-dir:
// needs a folder"): CLI11 alone would take the next argument, even a flag, as the value.
// Checks added to it see only non-empty values.
CLI::Option* AddText(CLI::App& app, const std::string& names, std::function<void(const std::string&)> take,
                     const std::string& need, const std::string& description);

// A flag taking one of the names `parse` knows (gpu::ParseMethod and the like) into *field; an
// AddText flag otherwise.
template <typename T>
CLI::Option* AddChoice(CLI::App& app, const std::string& names, T* field,
                       std::optional<T> (*parse)(std::string_view), const std::string& need,
                       const std::string& description) {
  return AddText(app, names, [field, parse](const std::string& v) { *field = *parse(v); }, need, description)
      ->transform(Accepts([parse](const std::string& v) { return parse(v).has_value(); }, need));
}

// -h, --help in `group`: reading it stops the parse with CLI::CallForHelp.
CLI::Option* AddHelpFlag(CLI::App& app, const std::string& group);

// Call once every flag is defined. Each flag then acts when it is read, left to right, as a
// hand-written loop would: a repeated flag's last value wins (repeatable ones add up), parsing
// stops at -h, and of several bad values the first is reported. Switches refuse a value
// ("--quiet=yes": "--quiet: takes no value"; "--quiet=true" is the same as "--quiet").
void ReadFlagsInOrder(CLI::App& app);

// --help as the tools print it: the app's description; then per group (in the order the groups
// were first used) "Group:" and one line per flag, "  -c, --concurrency N" (Option::option_text
// names the value) with its description from column `width` (a "\n" in it continues at that
// column); then a blank line and the app's footer.
void UseGroupedHelp(CLI::App& app, size_t width);

// Parses argv into what the flags' definitions fill. nullopt when that worked or stopped at -h
// (*help is then set); else the usage error: CLI11's message, except that a missing value reads
// "--flag: needs a value" and an unknown flag "unknown argument '--frobnicate'" (the first in
// argv; also when -h comes after it, as a left-to-right reading would find it first).
std::optional<std::string> ParseFlags(CLI::App& app, int argc, const char* const* argv, bool* help);

// The --help text of the flags `define` adds to an app for an Options.
template <typename Options>
std::string HelpText(void (*define)(CLI::App&, Options&)) {
  Options unused;
  CLI::App app;
  define(app, unused);
  return app.help();
}

// The flags `define` adds, parsed into a fresh Options (ParseFlags), then, unless -h stopped
// the parse (Options::help), checked as a whole by check(app, options): the options, or the
// first usage error. Parsed is ParsedCli or ParsedLoadCli ({options, error}).
template <typename Parsed, typename Options, typename Check>
Parsed ParseAndCheck(int argc, const char* const* argv, void (*define)(CLI::App&, Options&),
                     Check&& check) {
  Options options;
  Parsed parsed;
  CLI::App app;
  define(app, options);
  std::optional<std::string> error = ParseFlags(app, argc, argv, &options.help);
  if (!error && !options.help) error = check(app, options);
  if (error) {
    parsed.error = *error;
    return parsed;
  }
  parsed.options = std::move(options);
  return parsed;
}

}  // namespace voxel::client
