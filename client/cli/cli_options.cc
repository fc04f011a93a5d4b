#include "client/cli/cli_options.h"

#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <string_view>

#include "client/cli/flag_values.h"
#include "gpu/option_names.h"

namespace voxel::client {

const char kCliUsage[] =
    R"(usage: voxelize INPUT... (-o OUT | --out-dir DIR [--format F]) (-r N | --voxel-size S)
                [--server TARGET | --local] [options]

Voxelizes triangle meshes into solid voxel volumes, through a voxelizer-server or in this
process. INPUT is a mesh file (.obj .ply .stl .off .gltf .glb .fbx .dae .3ds, or .drc sent as
it is) or a folder, searched recursively; multi-mesh scenes are merged with their node
transforms.

Where:
  --server TARGET     send each job to a voxelizer-server, in gRPC target syntax:
                      localhost:50051, or dns:///voxelizer:50051 to spread jobs round-robin
                      over every address the name resolves to
  --local             run the engine in this process (the default without --server)

Output:
  -o, --output OUT    the output file, its format from the extension; repeat -o to write
                      several formats of one input (e.g. -o a.binvox -o a.png)
  --out-dir DIR       for many inputs: DIR/<input's name>.<format>, keeping the folders'
                      layout below each input folder
  --format F[,F...]   formats for --out-dir (default binvox):
                        binvox  binvox's format; the grid is made cubic (binvox has one size)
                        vox     MagicaVoxel; volumes over 256 become a scene of 256^3 models
                        nrrd    NRRD uint8 0/1, with space origin and spacing
                        raw     uint8 0/1, x fastest, plus OUT.json with dims, origin, size
                        png     preview: three silhouettes and the middle z slice
  --skip-existing     leave inputs whose outputs all exist (resume a batch)

Grid:
  -r, --resolution N  voxels along the longest side of the box (1..4096)
  --voxel-size S      edge of one voxel in mesh units, instead of -r
  --bounds X0 Y0 Z0 X1 Y1 Z1
                      voxelize this box instead of the mesh's bounding box
  --padding P         empty voxels added on every side (default 0)
  --cubic             make the grid a cube (implied by binvox output)

Method:
  --method M          grouped (default): per-part parity voted over three axes;
                      traditional: the whole mesh as one group;
                      x | y | z: parity along that one axis only, no vote
  --mode M            solid (default) | surface (voxels touched by a triangle) |
                      solid+surface (their union)
  --vote V            leak-aware (default): a part whose column crosses its surface an
                      odd number of times abstains there; plain: every part always votes
  --grouping G        adaptive (default) joins open pieces whose seams coincide;
                      components uses connected components only
  --no-batching       one pass per part instead of sharing passes (for comparison)

Service:
  --deadline D        per attempt: seconds, or 500ms, 30s, 5m (default none)
  --retries N         further attempts after UNAVAILABLE or RESOURCE_EXHAUSTED, with
                      exponential backoff and jitter (default 6: about 16 s in all)
  -j, --jobs N        files in flight at once (default 1)
  --quantization-bits B
                      Draco position bits for upload: 0 (default) sends exact floats, so the
                      server voxelizes exactly what --local would; auto picks the fewest bits
                      that keep every face and part with an error under 1/10 voxel (a smaller
                      upload; voxels within that error of the surface may differ); N forces N
                      bits (refused if faces or parts would change)

Engine (--local):
  --backend B         auto (default): GL on a hardware EGL device, else the CPU backend;
                      gl: GL on any EGL device or fail; cpu
  --egl-device D      auto (hardware such as NVIDIA first, then Mesa's software device),
                      hardware, software, or an index of eglQueryDevicesEXT

Security (for --server and --health; see docs/reliability.md):
)" VOXEL_CHANNEL_SECURITY_USAGE R"(
Health:
  --health TARGET     only ask TARGET's grpc.health.v1 service: prints SERVING (exit 0) or
                      NOT_SERVING / the error (exit 1); --deadline bounds it (default 5 s).
                      The container's HEALTHCHECK runs this.

Reporting:
  --quiet             no progress bar and no per-file summaries (errors still print)
  --stats             one JSON object per file on stdout (counts and stage timings)
  -h, --help          show this help

A progress bar is drawn on stderr when it is a terminal. Exit status: 0 when every file
succeeded (or was skipped), 1 when any failed (each is named in the final report), 2 on a
usage error.
)";

namespace {

// The flags that take values: each parses its value into the options, or says what it needs.
using ValueFlag = std::function<std::optional<std::string>(const std::string&, CliOptions&)>;

template <typename T>
ValueFlag Named(std::optional<T> (*parse)(std::string_view), T* (*field)(CliOptions&),
                std::string need) {
  return [=](const std::string& v, CliOptions& o) -> std::optional<std::string> {
    std::optional<T> parsed = parse(v);
    if (!parsed) return need;
    *field(o) = *parsed;
    return std::nullopt;
  };
}

std::map<std::string, ValueFlag>* WithSecurityFlags(std::map<std::string, ValueFlag>* flags) {
  for (const std::string& name : SecurityValueFlags())
    (*flags)[name] = [name](const std::string& v, CliOptions& o) {
      return ApplySecurityFlag(name, v, &o.security);
    };
  return flags;
}

const std::map<std::string, ValueFlag>& ValueFlags() {
  static const auto* flags = WithSecurityFlags(new std::map<std::string, ValueFlag>{
      {"--output",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         if (v.empty()) return "needs an output file";
         o.outputs.push_back(v);
         return std::nullopt;
       }},
      {"--out-dir",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         if (v.empty()) return "needs a folder";
         o.out_dir = v;
         return std::nullopt;
       }},
      {"--format",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         o.formats.clear();
         for (const std::string& name : SplitCommas(v)) {
           StatusOr<io::VolumeFormat> f = io::ParseVolumeFormat(name);
           if (!f.ok()) return f.status().message();
           o.formats.push_back(f.value());
         }
         return std::nullopt;
       }},
      {"--resolution",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         std::optional<uint64_t> n = ParseUnsigned(v, std::numeric_limits<uint32_t>::max());
         if (!n || *n == 0) return "needs a positive integer";
         o.job.resolution = uint32_t(*n);
         return std::nullopt;
       }},
      {"--voxel-size",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         std::optional<double> s = ParseFinite(v);
         if (!s || !(*s > 0.0)) return "needs a positive number";
         o.job.voxel_size = *s;
         return std::nullopt;
       }},
      {"--padding",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         std::optional<uint64_t> n = ParseUnsigned(v, 4096);
         if (!n) return "needs an integer in 0..4096";
         o.job.padding = uint32_t(*n);
         return std::nullopt;
       }},
      {"--method", Named<gpu::Method>(&gpu::ParseMethod,
                                      [](CliOptions& o) { return &o.job.engine.method; },
                                      "must be grouped, traditional, x, y or z")},
      {"--mode", Named<gpu::Mode>(&gpu::ParseMode,
                                  [](CliOptions& o) { return &o.job.engine.mode; },
                                  "must be solid, surface or solid+surface")},
      {"--vote", Named<gpu::Vote>(&gpu::ParseVote,
                                  [](CliOptions& o) { return &o.job.engine.vote; },
                                  "must be leak-aware or plain")},
      {"--grouping", Named<gpu::Grouping>(&gpu::ParseGrouping,
                                          [](CliOptions& o) { return &o.job.engine.grouping; },
                                          "must be adaptive or components")},
      {"--health",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         if (v.empty()) return "needs a gRPC target such as localhost:50051";
         o.health_target = v;
         return std::nullopt;
       }},
      {"--server",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         if (v.empty()) return "needs a gRPC target such as localhost:50051";
         o.server = v;
         return std::nullopt;
       }},
      {"--deadline",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         std::optional<std::chrono::milliseconds> d = ParseDuration(v);
         if (!d) return "needs a positive duration: seconds, or e.g. 500ms, 30s, 5m";
         o.deadline = *d;
         return std::nullopt;
       }},
      {"--retries",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         std::optional<uint64_t> n = ParseUnsigned(v, 100);
         if (!n) return "needs an integer in 0..100";
         o.retries = int(*n);
         return std::nullopt;
       }},
      {"--jobs",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         std::optional<uint64_t> n = ParseUnsigned(v, 256);
         if (!n || *n == 0) return "needs an integer in 1..256";
         o.jobs = unsigned(*n);
         return std::nullopt;
       }},
      {"--quantization-bits",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         if (v == "auto") {
           o.position_bits = -1;
           return std::nullopt;
         }
         std::optional<uint64_t> n = ParseUnsigned(v, 30);
         if (!n) return "must be auto, 0 (exact) or 1..30";
         o.position_bits = int(*n);
         return std::nullopt;
       }},
      {"--backend",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         StatusOr<gpu::BackendKind> kind = gpu::ParseBackendKind(v);
         if (!kind.ok()) return "must be auto, gl or cpu";
         o.backend.kind = kind.value();
         return std::nullopt;
       }},
      {"--egl-device",
       [](const std::string& v, CliOptions& o) -> std::optional<std::string> {
         if (v.empty()) return "must be auto, hardware, software or a device index";
         o.backend.egl_device = v;
         return std::nullopt;
       }},
  });
  return *flags;
}

const std::map<std::string, std::function<void(CliOptions&)>>& SwitchFlags() {
  static const auto* flags = new std::map<std::string, std::function<void(CliOptions&)>>{
      {"--local", [](CliOptions& o) { o.server.clear(); }},
      {"--tls", [](CliOptions& o) { o.security.tls = true; }},
      {"--no-batching", [](CliOptions& o) { o.job.engine.batching = false; }},
      {"--cubic", [](CliOptions& o) { o.job.cubic = true; }},
      {"--skip-existing", [](CliOptions& o) { o.skip_existing = true; }},
      {"--quiet", [](CliOptions& o) { o.quiet = true; }},
      {"--stats", [](CliOptions& o) { o.stats = true; }},
      {"--help", [](CliOptions& o) { o.help = true; }},
  };
  return *flags;
}

std::string LongName(const std::string& flag) {
  if (flag == "-o") return "--output";
  if (flag == "-r") return "--resolution";
  if (flag == "-j") return "--jobs";
  if (flag == "-h") return "--help";
  return flag;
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

ParsedCli ParseCli(int argc, const char* const* argv) {
  CliOptions options;
  ParsedCli parsed;
  for (int i = 1; i < argc; ++i) {
    std::string flag = argv[i];
    std::optional<std::string> inline_value;
    if (flag.rfind("--", 0) == 0) {
      if (const size_t eq = flag.find('='); eq != std::string::npos) {
        inline_value = flag.substr(eq + 1);
        flag.resize(eq);
      }
    }
    if (flag.size() < 2 || flag[0] != '-') {
      options.inputs.push_back(flag);
      continue;
    }
    const std::string name = LongName(flag);
    if (name == "--bounds") {
      double v[6];
      for (double& c : v) {
        std::optional<double> d = i + 1 < argc ? ParseFinite(argv[i + 1]) : std::nullopt;
        if (!d) {
          parsed.error = "--bounds: needs six numbers X0 Y0 Z0 X1 Y1 Z1";
          return parsed;
        }
        c = *d;
        ++i;
      }
      if (!(v[0] < v[3] && v[1] < v[4] && v[2] < v[5])) {
        parsed.error = "--bounds: X0 Y0 Z0 must be below X1 Y1 Z1 on every axis";
        return parsed;
      }
      Box3 box;
      box.min = {v[0], v[1], v[2]};
      box.max = {v[3], v[4], v[5]};
      box.empty = false;
      options.job.bounds = box;
    } else if (auto s = SwitchFlags().find(name); s != SwitchFlags().end()) {
      if (inline_value) {
        parsed.error = flag + ": takes no value";
        return parsed;
      }
      s->second(options);
      if (options.help) {
        parsed.options = std::move(options);
        return parsed;
      }
    } else if (auto f = ValueFlags().find(name); f != ValueFlags().end()) {
      if (!inline_value && i + 1 >= argc) {
        parsed.error = flag + ": needs a value";
        return parsed;
      }
      const std::string value = inline_value ? *inline_value : std::string(argv[++i]);
      if (std::optional<std::string> need = f->second(value, options)) {
        parsed.error = flag + ": " + *need;
        return parsed;
      }
    } else {
      parsed.error = "unknown argument '" + std::string(argv[i]) + "'";
      return parsed;
    }
  }
  if (std::optional<std::string> error = CheckCombination(options)) {
    parsed.error = *error;
    return parsed;
  }
  parsed.options = std::move(options);
  return parsed;
}

}  // namespace voxel::client
