#include "client/load/load_options.h"

#include <cstdint>
#include <limits>

#include <CLI/CLI.hpp>

#include "client/cli/flag_rules.h"
#include "client/cli/security_flags.h"
#include "gpu/option_names.h"

namespace voxel::client {
namespace {

constexpr char kDescription[] =
    R"(usage: voxelize-load --target TARGET [options] MESH...

Sends Voxelize calls to a voxelizer-server and reports throughput, latency and status codes.
MESH: mesh files (any format voxelize reads; .drc sent as it is) or folders of them; each call
takes the next mesh, round robin.
)";

constexpr char kFooter[] =
    R"(Exit status: 0 when the error rate is at most --max-error-rate, 1 above it, 2 on a usage
error or a mesh or credential file that cannot be read.
)";

constexpr char kNeedFraction[] = "needs a fraction in 0..1";
constexpr char kNeedFormat[] = "must be text, json or csv";
constexpr char kNeedTargets[] = "needs gRPC targets";

// Every flag, in the order --help lists them; parsing fills `o`, which must outlive `app`'s use.
void DefineFlags(CLI::App& app, LoadOptions& o) {
  LoadPlan& plan = o.plan;
  app.description(kDescription);
  app.footer(kFooter);
  app.add_option("meshes", o.inputs, "mesh files and folders");

  app.option_defaults()->group("Calls");
  AddText(
      app, "--target",
      [&plan](const std::string& list) {
        for (const std::string& target : CommaItems(list)) plan.targets.push_back(target);
      },
      kNeedTargets,
      "gRPC target(s), e.g. localhost:50051 or dns:///voxelizer:50051\n"
      "(repeatable); calls rotate over them")
      ->option_text("T[,T...]")
      ->transform(CommaList(NonEmpty(kNeedTargets)));
  app.add_option("-c,--concurrency", plan.concurrency, "workers, i.e. calls in flight at most (default 4)")
      ->option_text("N")
      ->transform(UnsignedIn(1, 4096, "needs an integer in 1..4096"));
  app.add_option("-n,--total", plan.total, "calls to make (default 100 unless --duration is given)")
      ->option_text("N")
      ->transform(UnsignedIn(1, uint64_t(1) << 40, "needs a positive integer"));
  app.add_option_function<int64_t>(
         "-z,--duration", [&plan](int64_t ms) { plan.duration = std::chrono::milliseconds(ms); },
         "run for D instead: 10s, 5m, 250ms")
      ->option_text("D")
      ->transform(DurationMs("needs a duration such as 10s or 5m"));
  app.add_option("--rps", plan.rps,
                 "open loop: start R calls per second (default 0: closed loop, each\n"
                 "worker starts its next call when its last one ends)")
      ->option_text("R")
      ->transform(FiniteIn(0.0, std::numeric_limits<double>::max(), "needs a non-negative number"));
  app.add_option("--connections", plan.connections, "TCP connections per target (default 1)")
      ->option_text("N")
      ->transform(UnsignedIn(1, 1024, "needs an integer in 1..1024"));

  app.option_defaults()->group("Requests");
  app.add_option_function<std::string>(
         "-r,--resolution",
         [&plan](const std::string& list) {
           plan.resolutions.clear();
           for (const std::string& item : CommaItems(list)) {
             uint32_t resolution = 0;
             CLI::detail::lexical_cast(item, resolution);  // checked by UnsignedIn
             plan.resolutions.push_back(resolution);
           }
         },
         "grid resolution, or a mix the calls rotate over (default 128)")
      ->option_text("R[,R...]")
      ->transform(CommaList(UnsignedIn(1, 1u << 20, "needs positive integers, e.g. 128 or 64,128,256")));
  app.add_option_function<int64_t>(
         "--deadline", [&plan](int64_t ms) { plan.deadline = std::chrono::milliseconds(ms); },
         "per call (default none)")
      ->option_text("D")
      ->transform(DurationMs("needs a duration such as 30s"));
  AddChoice(app, "--method", &plan.job.engine.method, &gpu::ParseMethod, "must be grouped, traditional, x, y or z",
            "as for voxelize (default grouped)")
      ->option_text("M");
  AddChoice(app, "--mode", &plan.job.engine.mode, &gpu::ParseMode, "must be solid, surface or solid+surface",
            "as for voxelize (default solid)")
      ->option_text("M");
  app.add_option("--invalid-fraction", plan.invalid_fraction,
                 "this fraction of the calls sends a request the server must refuse\n"
                 "(truncated or random uploads, bad options), rotating over the kinds;\n"
                 "an error is then any status other than the expected one (default 0)")
      ->option_text("F")
      ->transform(FiniteIn(0.0, 1.0, kNeedFraction));

  AddSecurityFlags(app, &o.security, "Security");

  app.option_defaults()->group("Report");
  AddText(app, "--format", [&o](const std::string& format) { o.format = format; }, kNeedFormat,
          "text (default), json or csv, on stdout")
      ->option_text("F")
      ->transform(Accepts([](const std::string& v) { return v == "text" || v == "json" || v == "csv"; },
                          kNeedFormat));
  app.add_option("--max-error-rate", o.max_error_rate,
                 "exit 1 when more than this fraction of calls failed (default 0)")
      ->option_text("X")
      ->transform(FiniteIn(0.0, 1.0, kNeedFraction));
  AddHelpFlag(app, "Report");

  ReadFlagsInOrder(app);
  UseGroupedHelp(app, 24);
}

// Combinations no single flag can check.
std::optional<std::string> CheckCombination(const CLI::App& app, LoadOptions& o) {
  if (std::optional<std::string> error = CheckSecurity(o.security)) return error;
  if (o.plan.targets.empty()) return "--target is required";
  if (o.inputs.empty()) return "at least one mesh is required";
  const bool have_total = app.count("--total") > 0;
  const bool have_duration = app.count("--duration") > 0;
  if (have_total && have_duration) return "give --total or --duration, not both";
  if (!have_total && !have_duration) o.plan.total = 100;
  return std::nullopt;
}

}  // namespace

const char* const kLoadUsage = [] {
  static const std::string* text = new std::string(HelpText(&DefineFlags));
  return text->c_str();
}();

ParsedLoadCli ParseLoadCli(int argc, const char* const* argv) {
  return ParseAndCheck<ParsedLoadCli>(
      argc, argv, &DefineFlags, [](const CLI::App& app, LoadOptions& o) { return CheckCombination(app, o); });
}

}  // namespace voxel::client
