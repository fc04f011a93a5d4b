#include "client/cli/flag_rules.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <utility>

namespace voxel::client {
namespace {

// A value that is refused unless the flag is a bare switch: CLI11 reads "--quiet" as "true"
// and "--quiet=yes" as "yes".
CLI::Validator NoValue() {
  return CLI::Validator(
      [](std::string& text) { return text == "true" ? std::string() : std::string("takes no value"); }, "");
}

std::string FlagNames(const CLI::Option& option) {
  std::string names;
  for (const std::string& s : option.get_snames()) names += (names.empty() ? "-" : ", -") + s;
  for (const std::string& l : option.get_lnames()) names += (names.empty() ? "--" : ", --") + l;
  if (!option.get_option_text().empty()) names += " " + option.get_option_text();
  return names;
}

std::string GroupedHelp(const CLI::App& app, size_t width) {
  std::ostringstream out;
  out << app.get_description();
  for (const std::string& group : app.get_groups()) {
    const std::vector<const CLI::Option*> options = app.get_options(
        [&group](const CLI::Option* o) { return o->get_group() == group && o->nonpositional(); });
    if (options.empty()) continue;
    out << "\n" << group << ":\n";
    for (const CLI::Option* option : options)
      CLI::detail::format_help(out, FlagNames(*option), option->get_description(), width);
  }
  out << "\n" << app.get_footer();
  return out.str();
}

}  // namespace

CLI::Validator UnsignedIn(uint64_t min, uint64_t max, std::string need) {
  return CLI::Validator(
      [min, max, need](std::string& text) -> std::string {
        if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos) return need;
        text.erase(0, std::min(text.find_first_not_of('0'), text.size() - 1));
        uint64_t value = 0;
        if (!CLI::detail::lexical_cast(text, value) || value < min || value > max) return need;
        return {};
      },
      "");
}

CLI::Validator FiniteIn(double min, double max, std::string need) {
  return CLI::Validator(
      [min, max, need](std::string& text) -> std::string {
        double value = 0.0;
        if (!CLI::detail::lexical_cast(text, value) || !std::isfinite(value) || value < min || value > max)
          return need;
        return {};
      },
      "");
}

CLI::Validator DurationMs(std::string need) {
  return CLI::Validator(
      [need](std::string& text) -> std::string {
        struct Unit {
          std::string_view suffix;
          double ms;
        };
        static constexpr Unit kUnits[] = {{"ms", 1.0}, {"s", 1e3}, {"m", 60e3}, {"h", 3600e3}};
        std::string number = text;
        double unit_ms = 1e3;  // plain seconds
        for (const Unit& unit : kUnits) {
          if (text.size() > unit.suffix.size() && std::string_view(text).ends_with(unit.suffix)) {
            number = text.substr(0, text.size() - unit.suffix.size());
            unit_ms = unit.ms;
            break;
          }
        }
        double value = 0.0;
        if (!CLI::detail::lexical_cast(number, value) || !std::isfinite(value) || !(value > 0.0) ||
            value * unit_ms > 1e12)
          return need;
        text = std::to_string(int64_t(std::ceil(value * unit_ms)));
        return {};
      },
      "");
}

CLI::Validator NonEmpty(std::string need) {
  return Accepts([](const std::string& text) { return !text.empty(); }, std::move(need));
}

CLI::Validator Accepts(std::function<bool(const std::string&)> accepts, std::string need) {
  return CLI::Validator(
      [accepts = std::move(accepts), need = std::move(need)](std::string& text) {
        return accepts(text) ? std::string() : need;
      },
      "");
}

CLI::Validator CommaList(CLI::Validator item) {
  return CLI::Validator(
      [item = std::move(item)](std::string& text) -> std::string {
        std::vector<std::string> items = CommaItems(text);
        for (std::string& i : items)
          if (std::string error = item(i); !error.empty()) return error;
        text = CLI::detail::join(items, ",");
        return {};
      },
      "");
}

std::vector<std::string> CommaItems(const std::string& text) {
  std::vector<std::string> items = CLI::detail::split(text, ',');
  if (!text.empty() && text.back() == ',') items.emplace_back();  // split drops a trailing ""
  return items;
}

CLI::Option* AddText(CLI::App& app, const std::string& names, std::function<void(const std::string&)> take,
                     const std::string& need, const std::string& description) {
  auto name = std::make_shared<std::string>();  // the long name, known once the option exists
  CLI::Option* option = app.add_option_function<std::string>(
      names,
      [name, take = std::move(take), need](const std::string& value) {
        // expected(0, 1): no value comes here as "", which CLI11 checks nothing on.
        if (value.empty()) throw CLI::ValidationError(*name, need);
        take(value);
      },
      description);
  option->expected(0, 1);
  *name = option->get_name();
  return option;
}

CLI::Option* AddHelpFlag(CLI::App& app, const std::string& group) {
  app.set_help_flag();
  return app.add_flag_callback("-h,--help", [] { throw CLI::CallForHelp(); }, "show this help")
      ->group(group);
}

void ReadFlagsInOrder(CLI::App& app) {
  for (CLI::Option* option : app.get_options()) {
    if (!option->nonpositional()) continue;
    option->trigger_on_parse();
    if (option->get_expected_max() == 0) option->check(NoValue());  // a switch
  }
}

void UseGroupedHelp(CLI::App& app, size_t width) {
  app.formatter_fn([width](const CLI::App* a, std::string, CLI::AppFormatMode) { return GroupedHelp(*a, width); });
}

std::optional<std::string> ParseFlags(CLI::App& app, int argc, const char* const* argv, bool* help) {
  try {
    app.parse(argc, argv);
    return std::nullopt;
  } catch (const CLI::CallForHelp&) {
    if (!app.remaining().empty()) return "unknown argument '" + app.remaining().front() + "'";
    *help = true;
    return std::nullopt;
  } catch (const CLI::ExtrasError&) {
    return "unknown argument '" + app.remaining().front() + "'";
  } catch (const CLI::ParseError& error) {
    const std::string text = error.what();
    // CLI11: "--flag: 1 required TYPE missing".
    if (dynamic_cast<const CLI::ArgumentMismatch*>(&error) != nullptr && text.ends_with(" missing")) {
      if (const size_t colon = text.find(": "); colon != std::string::npos)
        return text.substr(0, colon) + ": needs a value";
    }
    return text;
  }
}

}  // namespace voxel::client
