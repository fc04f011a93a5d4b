#include "client/cli/cli_options.h"

#include <algorithm>
#include <cstdint>
#include <limits>

#include <CLI/CLI.hpp>

#include "client/cli/flag_rules.h"
#include "client/cli/security_flags.h"
#include "gpu/option_names.h"

namespace voxel::client {
namespace {

constexpr char kDescription[] =
    R"(usage: voxelize INPUT... (-o OUT | --out-dir DIR [--format F]) (-r N | --voxel-size S)
                [--server TARGET | --local] [options]

Voxelizes triangle meshes into solid voxel volumes, through a voxelizer-server or in this
process. INPUT is a mesh file (.obj .ply .stl .off .gltf .glb .fbx .dae .3ds, or .drc sent as
it is) or a folder, searched recursively; multi-mesh scenes are merged with their node
transforms.
)";

constexpr char kFooter[] =
    R"(A progress bar is drawn on stderr when it is a terminal. Exit status: 0 when every file
succeeded (or was skipped), 1 when any failed (each is named in the final report), 2 on a
usage error.
)";

constexpr char kNeedTarget[] = "needs a gRPC target such as localhost:50051";
constexpr char kNeedBounds[] = "needs six numbers X0 Y0 Z0 X1 Y1 Z1";

// One --format name, answered with ParseVolumeFormat's message.
CLI::Validator VolumeFormatName() {
  return CLI::Validator(
      [](std::string& name) {
        StatusOr<io::VolumeFormat> format = io::ParseVolumeFormat(name);
        return format.ok() ? std::string() : std::string(format.status().message());
      },
      "");
}

// Every flag, in the order --help lists them; parsing fills `o`, which must outlive `app`'s use.
void DefineFlags(CLI::App& app, CliOptions& o) {
  app.description(kDescription);
  app.footer(kFooter);
  app.add_option("inputs", o.inputs, "mesh files and folders");

  app.option_defaults()->group("Where");
  AddText(app, "--server", [&o](const std::string& target) { o.server = target; }, kNeedTarget,
          "send each job to a voxelizer-server, in gRPC target syntax:\n"
          "localhost:50051, or dns:///voxelizer:50051 to spread jobs round-robin\n"
          "over every address the name resolves to; with --split, a list:\n"
          "hostA:50051,hostB:50051")
      ->option_text("TARGET");
  app.add_option("--split", o.split,
                 "cut each job into N ranges of x slabs, sent in parallel to the\n"
                 "--server targets in turn (a range that fails is retried on the next);\n"
                 "the file is the same as unsplit (default 1: no split)")
      ->option_text("N")
      ->transform(UnsignedIn(1, 1024, "needs an integer in 1..1024"));
  app.add_flag_callback("--local", [&o] { o.server.clear(); },
                        "run the engine in this process (the default without --server)");

  app.option_defaults()->group("Output");
  AddText(app, "-o,--output", [&o](const std::string& out) { o.outputs.push_back(out); },
          "needs an output file",
          "the output file, its format from the extension; repeat -o to write\n"
          "several formats of one input (e.g. -o a.binvox -o a.png)")
      ->option_text("OUT");
  AddText(app, "--out-dir", [&o](const std::string& dir) { o.out_dir = dir; }, "needs a folder",
          "for many inputs: DIR/<input's name>.<format>, keeping the folders'\n"
          "layout below each input folder")
      ->option_text("DIR");
  AddText(
      app, "--format",
      [&o](const std::string& list) {
        o.formats.clear();
        for (const std::string& name : CommaItems(list)) o.formats.push_back(io::ParseVolumeFormat(name).value());
      },
      std::string(io::ParseVolumeFormat("").status().message()),
      "formats for --out-dir (default binvox):\n"
      "  binvox  binvox's format; the grid is made cubic (binvox has one size)\n"
      "  vox     MagicaVoxel; volumes over 256 become a scene of 256^3 models\n"
      "  nrrd    NRRD uint8 0/1, axes z y x (x slowest), space origin and spacing\n"
      "  raw     uint8 0/1, x fastest, plus OUT.json with dims, origin, size\n"
      "  png     preview: three silhouettes and the middle z slice\n"
      "  vdb     OpenVDB fog FloatGrid \"solid\" (1 = solid), placed in world units\n"
      "  npy     numpy uint8 0/1, shape (nx, ny, nz): array[x, y, z]\n"
      "  npz     numpy archive: volume as npy, origin and voxel_size; compressed\n"
      "binvox, nrrd, npy and png are written as the voxels are made, without\n"
      "holding the volume, unless another format is asked for beside them:\n"
      "then, like the others, once the volume is whole")
      ->option_text("F[,F...]")
      ->transform(CommaList(VolumeFormatName()));
  app.add_flag("--skip-existing", o.skip_existing, "leave inputs whose outputs all exist (resume a batch)");

  app.option_defaults()->group("Grid");
  app.add_option("-r,--resolution", o.job.resolution, "voxels along the longest side of the box (1..4096)")
      ->option_text("N")
      ->transform(UnsignedIn(1, std::numeric_limits<uint32_t>::max(), "needs a positive integer"));
  app.add_option("--voxel-size", o.job.voxel_size, "edge of one voxel in mesh units, instead of -r")
      ->option_text("S")
      ->transform(FiniteIn(std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::max(),
                           "needs a positive number"));
  app.add_option_function<std::vector<double>>(
         "--bounds",
         [&o](const std::vector<double>& v) {
           if (v.size() != 6) throw CLI::ValidationError("--bounds", kNeedBounds);
           if (!(v[0] < v[3] && v[1] < v[4] && v[2] < v[5]))
             throw CLI::ValidationError("--bounds", "X0 Y0 Z0 must be below X1 Y1 Z1 on every axis");
           Box3 box;
           box.min = {v[0], v[1], v[2]};
           box.max = {v[3], v[4], v[5]};
           box.empty = false;
           o.job.bounds = box;
         },
         "voxelize this box instead of the mesh's bounding box")
      ->expected(1, 6)  // fewer than six reach the callback, which says what is missing
      ->allow_extra_args(false)  // a seventh is an input
      ->option_text("X0 Y0 Z0 X1 Y1 Z1")
      ->transform(FiniteIn(std::numeric_limits<double>::lowest(), std::numeric_limits<double>::max(),
                           kNeedBounds));
  app.add_option("--padding", o.job.padding, "empty voxels added on every side (default 0)")
      ->option_text("P")
      ->transform(UnsignedIn(0, 4096, "needs an integer in 0..4096"));
  app.add_flag("--cubic", o.job.cubic, "make the grid a cube (implied by binvox output)");

  app.option_defaults()->group("Method");
  AddChoice(app, "--method", &o.job.engine.method, &gpu::ParseMethod, "must be grouped, traditional, x, y or z",
            "grouped (default): per-part parity voted over three axes;\n"
            "traditional: the whole mesh as one group;\n"
            "x | y | z: parity along that one axis only, no vote")
      ->option_text("M");
  AddChoice(app, "--mode", &o.job.engine.mode, &gpu::ParseMode, "must be solid, surface or solid+surface",
            "solid (default) | surface (voxels touched by a triangle) |\n"
            "solid+surface (their union)")
      ->option_text("M");
  AddChoice(app, "--vote", &o.job.engine.vote, &gpu::ParseVote, "must be winding, leak-aware or plain",
            "leak-aware (default): a part whose column crosses its surface an\n"
            "odd number of times abstains there; winding: leak-aware, and where\n"
            "a column leaks the mesh's generalized winding number decides (most\n"
            "accurate on open meshes, slower); plain: every part always votes")
      ->option_text("V");
  AddChoice(app, "--grouping", &o.job.engine.grouping, &gpu::ParseGrouping, "must be adaptive or components",
            "adaptive (default) joins open pieces whose seams coincide;\n"
            "components uses connected components only")
      ->option_text("G");
  app.add_flag_callback("--no-batching", [&o] { o.job.engine.batching = false; },
                        "one pass per part instead of sharing passes (for comparison)");

  app.option_defaults()->group("Service");
  app.add_option_function<int64_t>(
         "--deadline", [&o](int64_t ms) { o.deadline = std::chrono::milliseconds(ms); },
         "per attempt: seconds, or 500ms, 30s, 5m (default none)")
      ->option_text("D")
      ->transform(DurationMs("needs a positive duration: seconds, or e.g. 500ms, 30s, 5m"));
  app.add_option("--retries", o.retries,
                 "further attempts after UNAVAILABLE or RESOURCE_EXHAUSTED, with\n"
                 "exponential backoff and jitter (default 6: about 16 s in all)")
      ->option_text("N")
      ->transform(UnsignedIn(0, 100, "needs an integer in 0..100"));
  app.add_option("-j,--jobs", o.jobs, "files in flight at once (default 1)")
      ->option_text("N")
      ->transform(UnsignedIn(1, 256, "needs an integer in 1..256"));
  app.add_option("--quantization-bits", o.position_bits,
                 "Draco position bits for upload: 0 (default) sends exact floats, so the\n"
                 "server voxelizes exactly what --local would; auto picks the fewest bits\n"
                 "that keep every face and part with an error under 1/10 voxel (a smaller\n"
                 "upload; voxels within that error of the surface may differ); N forces N\n"
                 "bits (refused if faces or parts would change)")
      ->option_text("B")
      ->transform(CLI::Validator(
          [bits = UnsignedIn(0, 30, "must be auto, 0 (exact) or 1..30")](std::string& v) {
            if (v != "auto") return bits(v);
            v = "-1";  // automatic
            return std::string();
          },
          ""));

  app.option_defaults()->group("Engine (--local)");
  AddText(app, "--backend", [&o](const std::string& v) { o.backend.kind = gpu::ParseBackendKind(v).value(); },
          "must be auto, gl or cpu",
          "auto (default): GL on a hardware EGL device, else the CPU backend;\n"
          "gl: GL on any EGL device or fail; cpu")
      ->option_text("B")
      ->transform(Accepts([](const std::string& v) { return gpu::ParseBackendKind(v).ok(); },
                          "must be auto, gl or cpu"));
  AddText(app, "--egl-device", [&o](const std::string& device) { o.backend.egl_device = device; },
          "must be auto, hardware, software or a device index",
          "auto (hardware such as NVIDIA first, then Mesa's software device),\n"
          "hardware, software, or an index of eglQueryDevicesEXT")
      ->option_text("D");

  AddSecurityFlags(app, &o.security, "Security (for --server and --health; see docs/reliability.md)");

  app.option_defaults()->group("Health");
  AddText(app, "--health", [&o](const std::string& target) { o.health_target = target; }, kNeedTarget,
          "only ask TARGET's grpc.health.v1 service: prints SERVING (exit 0) or\n"
          "NOT_SERVING / the error (exit 1); --deadline bounds it (default 5 s).\n"
          "The container's HEALTHCHECK runs this.")
      ->option_text("TARGET");

  app.option_defaults()->group("Reporting");
  app.add_flag("--quiet", o.quiet, "no progress bar and no per-file summaries (errors still print)");
  app.add_flag("--stats", o.stats, "one JSON object per file on stdout (counts and stage timings)");
  AddHelpFlag(app, "Reporting");

  ReadFlagsInOrder(app);
  UseGroupedHelp(app, 22);
}

// Combinations no single flag can check.
std::optional<std::string> CheckCombination(CliOptions& o) {
  if (std::optional<std::string> error = CheckSecurity(o.security)) return error;
  if (!o.health_target.empty()) {
    if (!o.inputs.empty() || !o.outputs.empty() || !o.out_dir.empty())
      return "--health takes no inputs or outputs";
    return std::nullopt;
  }
  if (o.inputs.empty()) return "an input mesh file or folder is required";
  o.server_targets.clear();
  for (size_t begin = 0; !o.server.empty() && begin <= o.server.size();) {
    const size_t comma = std::min(o.server.find(',', begin), o.server.size());
    if (comma == begin) return "--server: an empty target in '" + o.server + "'";
    o.server_targets.push_back(o.server.substr(begin, comma - begin));
    begin = comma + 1;
  }
  if (o.server_targets.size() > 1 && o.split == 1)
    return "--server: a list of targets goes with --split N";
  if (o.split > 1 && o.server.empty()) return "--split needs --server";
  if (o.outputs.empty() == o.out_dir.empty()) return "give -o OUT (one input) or --out-dir DIR";
  if (!o.outputs.empty()) {
    if (o.inputs.size() != 1) return "-o takes one input; use --out-dir for several";
    if (!o.formats.empty()) return "--format goes with --out-dir; -o takes the format from its extension";
    for (const std::string& out : o.outputs) {
      StatusOr<io::VolumeFormat> f = io::FormatFromPath(out);
      if (!f.ok()) return "-o " + out + ": " + f.status().message();
      o.formats.push_back(f.value());
    }
  }
  if (o.formats.empty()) o.formats.push_back(io::VolumeFormat::kBinvox);
  if ((o.job.resolution > 0) == (o.job.voxel_size > 0.0))
    return "give exactly one of -r N and --voxel-size S";
  for (io::VolumeFormat f : o.formats)
    if (io::FormatNeedsCubicGrid(f)) o.job.cubic = true;
  return std::nullopt;
}

}  // namespace

const char* const kCliUsage = [] {
  static const std::string* text = new std::string(HelpText(&DefineFlags));
  return text->c_str();
}();

ParsedCli ParseCli(int argc, const char* const* argv) {
  return ParseAndCheck<ParsedCli>(argc, argv, &DefineFlags,
                                   [](const CLI::App&, CliOptions& o) { return CheckCombination(o); });
}

}  // namespace voxel::client
