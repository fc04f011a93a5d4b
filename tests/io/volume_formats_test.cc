#include "io/volume_formats.h"

#include <gtest/gtest.h>
#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <glm/vec4.hpp>
#include <glm/vector_relational.hpp>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "io/nrrd_writer.h"
#include "io/png_preview.h"
#include "io/raw_writer.h"
#include "io/volume_stream_writer.h"
#include "io/vox_writer.h"
#include "tests/common/random_volume.h"

// Each format is read back by a minimal reader written here from the format's description, not
// from the writer's code, so that a mistake shared by writer and reader is unlikely.
namespace voxel::client {
namespace {

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + std::to_string(getpid()) + "_" + name;
}

// Removes the file (and a raw file's sidecar) when the test ends, pass or fail.
struct ScopedPath {
  explicit ScopedPath(const std::string& name) : path(TempPath(name)) {}
  ~ScopedPath() {
    std::remove(path.c_str());
    std::remove((path + ".json").c_str());
  }
  std::string path;
};

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

bool Exists(const std::string& path) { return std::filesystem::exists(path); }

// A ball (long runs) plus scattered voxels (short ones), off-center so that a swapped or
// mirrored axis shows.
BitVolume TestVolume(glm::uvec3 d, uint32_t seed) {
  BitVolume v = voxel::testing::RandomVolume(d, seed, 0.03);
  const glm::dvec3 c = glm::dvec3(d) * glm::dvec3(0.4, 0.55, 0.45);
  const double r = 0.35 * std::min({d.x, d.y, d.z});
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t z = 0; z < d.z; ++z) {
        const glm::dvec3 p = glm::dvec3(x, y, z) + 0.5 - c;
        if (p.x * p.x + p.y * p.y + p.z * p.z < r * r) v.Set(x, y, z);
      }
  v.Set(d.x - 1, d.y - 1, d.z - 1);  // the far corner, to catch off-by-one extents
  return v;
}

Grid TestGrid(glm::uvec3 d) {
  Grid grid;
  grid.dims = d;
  grid.origin = {-1.25, 0.1, 12345.678901234567};
  grid.voxel_size = 0.0271828182845;
  return grid;
}

::testing::AssertionResult SameVoxels(const BitVolume& got, const BitVolume& want) {
  if (got.dims() != want.dims()) return ::testing::AssertionFailure() << "dims differ";
  const glm::uvec3 d = want.dims();
  uint64_t wrong = 0;
  std::string first;
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t z = 0; z < d.z; ++z)
        if (got.Get(x, y, z) != want.Get(x, y, z) && wrong++ == 0)
          first = std::to_string(x) + "," + std::to_string(y) + "," + std::to_string(z);
  if (wrong == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << wrong << " voxels differ, first at " << first;
}

// Little-endian reads with bounds checks; a short read fails the reader, never crashes.
struct ByteReader {
  std::string_view bytes;
  size_t pos = 0;
  bool ok = true;

  bool Has(size_t n) {
    ok = ok && pos + n <= bytes.size();
    return ok;
  }
  int32_t I32() {
    if (!Has(4)) return 0;
    uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | uint8_t(bytes[pos + size_t(i)]);
    pos += 4;
    return int32_t(v);
  }
  std::string Str(size_t n) {
    if (!Has(n)) return "";
    std::string s(bytes.substr(pos, n));
    pos += n;
    return s;
  }
  std::map<std::string, std::string> Dict() {
    std::map<std::string, std::string> dict;
    const int32_t n = I32();
    for (int32_t i = 0; i < n && ok; ++i) {
      const std::string key = Str(size_t(I32()));
      dict[key] = Str(size_t(I32()));
    }
    return dict;
  }
};

// --- .vox: chunks, models, and the scene graph's translations --------------------------------

struct VoxModel {
  glm::ivec3 size;
  std::vector<glm::ivec4> voxels;  // x, y, z, colour index
};
struct VoxNode {
  std::string kind;
  std::vector<int32_t> children;  // nTRN: one child; nGRP: many
  glm::ivec3 translation{0};      // nTRN only
  int32_t model = -1;             // nSHP only
};
struct VoxFile {
  std::vector<VoxModel> models;
  std::map<int32_t, VoxNode> nodes;
  int rgba_chunks = 0;
};

StatusOr<VoxFile> ParseVox(std::string_view bytes) {
  ByteReader in{bytes};
  if (in.Str(4) != "VOX " || in.I32() != 150) return InvalidArgument("bad magic or version");
  if (in.Str(4) != "MAIN" || in.I32() != 0) return InvalidArgument("no MAIN chunk");
  const int32_t children = in.I32();
  if (!in.ok || size_t(children) != bytes.size() - in.pos)
    return InvalidArgument("MAIN children size != remaining bytes");
  VoxFile file;
  while (in.ok && in.pos < bytes.size()) {
    const std::string id = in.Str(4);
    const int32_t content = in.I32(), nested = in.I32();
    if (!in.Has(size_t(content)) || nested != 0) return InvalidArgument("bad chunk " + id);
    ByteReader c{bytes.substr(in.pos, size_t(content))};
    in.pos += size_t(content);
    if (id == "SIZE") {
      file.models.push_back({{c.I32(), c.I32(), c.I32()}, {}});
    } else if (id == "XYZI") {
      if (file.models.empty() || !file.models.back().voxels.empty())
        return InvalidArgument("XYZI without its SIZE");
      const int32_t n = c.I32();
      if (size_t(content) != 4 + 4 * size_t(n)) return InvalidArgument("XYZI size mismatch");
      for (int32_t i = 0; i < n; ++i) {
        const std::string v = c.Str(4);
        file.models.back().voxels.push_back(
            {uint8_t(v[0]), uint8_t(v[1]), uint8_t(v[2]), uint8_t(v[3])});
      }
    } else if (id == "nTRN") {
      const int32_t node = c.I32();
      c.Dict();
      VoxNode n{id, {c.I32()}};
      const int32_t reserved = c.I32();
      c.I32();  // layer
      if (reserved != -1 || c.I32() != 1) return InvalidArgument("nTRN: reserved or frames");
      std::map<std::string, std::string> frame = c.Dict();
      if (frame.count("_t")) {
        const char* t = frame["_t"].c_str();
        char* end = nullptr;
        for (int a = 0; a < 3; ++a, t = end) n.translation[a] = int(std::strtol(t, &end, 10));
        if (*end != '\0') return InvalidArgument("nTRN: bad _t '" + frame["_t"] + "'");
      }
      file.nodes[node] = n;
    } else if (id == "nGRP") {
      const int32_t node = c.I32();
      c.Dict();
      VoxNode n{id, {}};
      const int32_t count = c.I32();
      for (int32_t i = 0; i < count && c.ok; ++i) n.children.push_back(c.I32());
      file.nodes[node] = n;
    } else if (id == "nSHP") {
      const int32_t node = c.I32();
      c.Dict();
      if (c.I32() != 1) return InvalidArgument("nSHP: not one model");
      VoxNode n{id, {}};
      n.model = c.I32();
      c.Dict();
      file.nodes[node] = n;
    } else if (id == "RGBA") {
      if (content != 1024) return InvalidArgument("RGBA: not 256 colours");
      ++file.rgba_chunks;
      continue;
    } else {
      continue;  // LAYR and the like carry nothing we check
    }
    if (!c.ok || c.pos != c.bytes.size()) return InvalidArgument("chunk " + id + " misparsed");
  }
  if (!in.ok) return InvalidArgument("truncated");
  return file;
}

// Places every model by the sum of translations from the root to its shape, minus its
// floor(size / 2) anchor, and maps vox (x, y, z) back to ours (x, z, y).
StatusOr<BitVolume> ReadVox(const std::string& path, glm::uvec3 dims) {
  ASSIGN_OR_RETURN(VoxFile file, ParseVox(ReadAll(path)));
  if (file.rgba_chunks != 1) return InvalidArgument("want one RGBA chunk");
  BitVolume volume(dims);
  uint64_t model_voxels = 0, placed_models = 0;
  std::vector<std::pair<int32_t, glm::ivec3>> stack = {{0, glm::ivec3(0)}};
  for (size_t steps = 0; !stack.empty(); ++steps) {
    if (steps > 2 * file.nodes.size()) return InvalidArgument("the scene graph has a cycle");
    auto [id, offset] = stack.back();
    stack.pop_back();
    if (!file.nodes.count(id)) return InvalidArgument("missing node " + std::to_string(id));
    const VoxNode& node = file.nodes[id];
    if (node.kind == "nTRN") {
      stack.push_back({node.children[0], offset + node.translation});
    } else if (node.kind == "nGRP") {
      for (int32_t child : node.children) stack.push_back({child, offset});
    } else {
      if (node.model < 0 || size_t(node.model) >= file.models.size())
        return InvalidArgument("nSHP: bad model id");
      const VoxModel& m = file.models[size_t(node.model)];
      const glm::ivec3 min = offset - m.size / 2;
      if (glm::any(glm::greaterThan(m.size, glm::ivec3(256))))
        return InvalidArgument("a model is larger than 256");
      ++placed_models;
      model_voxels += uint64_t(m.size.x) * m.size.y * m.size.z;
      for (const glm::ivec4& v : m.voxels) {
        if (v.w != 1) return InvalidArgument("colour index is not 1");
        if (glm::any(glm::greaterThanEqual(glm::ivec3(v), m.size)))
          return InvalidArgument("voxel outside its model");
        const glm::ivec3 w = min + glm::ivec3(v);  // vox world coordinates
        if (w.x < 0 || w.y < 0 || w.z < 0 || uint32_t(w.x) >= dims.x || uint32_t(w.z) >= dims.y ||
            uint32_t(w.y) >= dims.z)
          return InvalidArgument("voxel outside the grid");
        if (volume.Get(uint32_t(w.x), uint32_t(w.z), uint32_t(w.y)))
          return InvalidArgument("voxel written twice");
        volume.Set(uint32_t(w.x), uint32_t(w.z), uint32_t(w.y));
      }
    }
  }
  // Every block is written (see vox_writer.h), so the models tile the grid exactly.
  if (placed_models != file.models.size() || model_voxels != uint64_t(dims.x) * dims.y * dims.z)
    return InvalidArgument("models do not tile the grid");
  return volume;
}

TEST(VoxTest, RoundTripOfOneModelKeepsEveryVoxel) {
  const glm::uvec3 dims(37, 20, 9);
  const BitVolume volume = TestVolume(dims, 1);
  ScopedPath file("one.vox");
  ASSERT_TRUE(io::WriteVox(file.path, volume, TestGrid(dims)).ok());
  StatusOr<BitVolume> read = ReadVox(file.path, dims);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_TRUE(SameVoxels(*read, volume));
  // Vox axes are (x, z, y) of ours: the one SIZE chunk says 37 9 20.
  const std::string bytes = ReadAll(file.path);
  const size_t size_chunk = bytes.find("SIZE");
  ASSERT_NE(size_chunk, std::string::npos);
  ByteReader size{std::string_view(bytes).substr(size_chunk + 12)};
  EXPECT_EQ(size.I32(), 37);
  EXPECT_EQ(size.I32(), 9);
  EXPECT_EQ(size.I32(), 20);
}

TEST(VoxTest, VolumesOver256AreSplitIntoPlacedModels) {
  // Odd and even remainders on every split axis, so floor(size / 2) anchoring is checked.
  for (const glm::uvec3 dims : {glm::uvec3(301, 10, 20), glm::uvec3(20, 261, 270)}) {
    SCOPED_TRACE(std::to_string(dims.x) + "x" + std::to_string(dims.y) + "x" +
                 std::to_string(dims.z));
    const BitVolume volume = TestVolume(dims, 2);
    ScopedPath file("split.vox");
    ASSERT_TRUE(io::WriteVox(file.path, volume, TestGrid(dims)).ok());
    StatusOr<BitVolume> read = ReadVox(file.path, dims);
    ASSERT_TRUE(read.ok()) << read.status().ToString();
    EXPECT_TRUE(SameVoxels(*read, volume));
    StatusOr<VoxFile> parsed = ParseVox(ReadAll(file.path));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(parsed->models.size(), 4u - 2u * (dims.x == 301));  // 2 or 2 x 2 blocks
  }
}

TEST(VoxTest, EmptyVolumeStillTilesTheGrid) {
  const glm::uvec3 dims(3, 4, 5);
  ScopedPath file("empty.vox");
  ASSERT_TRUE(io::WriteVox(file.path, BitVolume(dims), TestGrid(dims)).ok());
  StatusOr<BitVolume> read = ReadVox(file.path, dims);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ(read->Count(), 0u);
}

// --- .nrrd: header lines, then bytes in slab order (z fastest) --------------------------------------------------

std::vector<double> Numbers(const std::string& text) {
  std::vector<double> out;
  const char* p = text.c_str();
  while (*p) {
    char* end = nullptr;
    const double v = std::strtod(p, &end);
    if (end == p) {
      ++p;  // skip '(', ',', ')', spaces
    } else {
      out.push_back(v);
      p = end;
    }
  }
  return out;
}

BitVolume FromXFastest(std::string_view samples, glm::uvec3 d, std::string* error) {
  BitVolume volume(d);
  if (samples.size() != size_t(d.x) * d.y * d.z) {
    *error = "expected " + std::to_string(size_t(d.x) * d.y * d.z) + " samples, got " +
             std::to_string(samples.size());
    return volume;
  }
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        const uint8_t s = uint8_t(samples[x + size_t(d.x) * (y + size_t(d.y) * z)]);
        if (s > 1) *error = "sample is neither 0 nor 1";
        if (s == 1) volume.Set(x, y, z);
      }
  return volume;
}

// A NRRD reader's rules (teem's format description): header lines "key: value" up to a blank
// line, the first axis of "sizes" fastest in the data, and sample (i0, i1, i2) at
// origin + i0 * dir0 + i1 * dir1 + i2 * dir2. Each direction must be +s along one world axis
// (what a reader with a diagonal or permuted frame sees); the voxels come back in world axes.
struct NrrdRead {
  std::map<std::string, std::string> fields;
  BitVolume volume;
  glm::dvec3 first_center{0};
};

StatusOr<NrrdRead> ReadNrrd(const std::string& bytes, double s) {
  if (bytes.rfind("NRRD0004\n", 0) != 0) return InvalidArgument("no NRRD0004 magic");
  const size_t end = bytes.find("\n\n");
  if (end == std::string::npos) return InvalidArgument("no blank line after the header");
  NrrdRead read;
  for (size_t pos = bytes.find('\n') + 1; pos <= end;) {
    const size_t eol = bytes.find('\n', pos);
    const std::string line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    if (line.empty() || line[0] == '#') continue;
    const size_t colon = line.find(": ");
    if (colon == std::string::npos) return InvalidArgument("bad header line '" + line + "'");
    read.fields[line.substr(0, colon)] = line.substr(colon + 2);
  }
  const std::vector<double> sizes = Numbers(read.fields["sizes"]);
  const std::vector<double> directions = Numbers(read.fields["space directions"]);
  const std::vector<double> origin = Numbers(read.fields["space origin"]);
  if (sizes.size() != 3 || directions.size() != 9 || origin.size() != 3)
    return InvalidArgument("sizes, space directions or space origin malformed");
  int world_axis[3];  // of each NRRD axis
  glm::uvec3 dims(0);
  for (int a = 0; a < 3; ++a) {
    world_axis[a] = -1;
    for (int w = 0; w < 3; ++w) {
      const double c = directions[size_t(3 * a + w)];
      if (c == 0.0) continue;
      if (c != s || world_axis[a] >= 0) return InvalidArgument("a direction is not +s along one axis");
      world_axis[a] = w;
    }
    if (world_axis[a] < 0 || dims[world_axis[a]] != 0) return InvalidArgument("axes do not map 1:1");
    dims[world_axis[a]] = uint32_t(sizes[size_t(a)]);
  }
  read.first_center = glm::dvec3(origin[0], origin[1], origin[2]);
  const std::string_view samples = std::string_view(bytes).substr(end + 2);
  const size_t n0 = size_t(sizes[0]), n1 = size_t(sizes[1]);
  if (samples.size() != n0 * n1 * size_t(sizes[2]))
    return InvalidArgument("expected " + std::to_string(n0 * n1 * size_t(sizes[2])) +
                           " samples, got " + std::to_string(samples.size()));
  read.volume = BitVolume(dims);
  for (size_t i = 0; i < samples.size(); ++i) {
    const size_t index[3] = {i % n0, i / n0 % n1, i / (n0 * n1)};
    glm::uvec3 voxel;
    for (int a = 0; a < 3; ++a) voxel[world_axis[a]] = uint32_t(index[a]);
    const uint8_t sample = uint8_t(samples[i]);
    if (sample > 1) return InvalidArgument("sample is neither 0 nor 1");
    if (sample == 1) read.volume.Set(voxel.x, voxel.y, voxel.z);
  }
  return read;
}

// Hands `volume` to `writer` one x slab at a time, as the engine does.
template <typename Writer>
Status StreamSlabs(const BitVolume& volume, Writer& writer) {
  const glm::uvec3 d = volume.dims();
  for (uint32_t x = 0; x < d.x; ++x) {
    BitVolume slab(glm::uvec3(1, d.y, d.z));
    for (uint32_t z = 0; z < d.z; ++z)
      for (uint32_t y = 0; y < d.y; ++y)
        if (volume.Get(x, y, z)) slab.Set(0, y, z);
    RETURN_IF_ERROR(writer.AddSlab(slab));
  }
  return writer.Finish();
}

TEST(NrrdTest, RoundTripKeepsEveryVoxelAndThePlacementOnNonCubicGrids) {
  for (const glm::uvec3 dims : {glm::uvec3(37, 20, 9), glm::uvec3(45, 70, 37), glm::uvec3(1, 1, 1)}) {
    for (const bool streamed : {false, true}) {
      SCOPED_TRACE(std::to_string(dims.x) + "x" + std::to_string(dims.y) + "x" +
                   std::to_string(dims.z) + (streamed ? " streamed" : " whole"));
      const BitVolume volume = TestVolume(dims, 3);
      const Grid grid = TestGrid(dims);
      ScopedPath file("volume.nrrd");
      if (streamed) {
        StatusOr<io::NrrdStreamWriter> writer = io::NrrdStreamWriter::Create(file.path, grid);
        ASSERT_TRUE(writer.ok()) << writer.status().ToString();
        EXPECT_FALSE(Exists(file.path)) << "nothing under the final name before Finish";
        ASSERT_TRUE(StreamSlabs(volume, *writer).ok());
      } else {
        ASSERT_TRUE(io::WriteNrrd(file.path, volume, grid).ok());
      }
      StatusOr<NrrdRead> read = ReadNrrd(ReadAll(file.path), grid.voxel_size);
      ASSERT_TRUE(read.ok()) << read.status().ToString();
      EXPECT_EQ(read->fields["type"], "uint8");
      EXPECT_EQ(read->fields["dimension"], "3");
      EXPECT_EQ(read->fields["encoding"], "raw");
      EXPECT_EQ(read->fields["kinds"], "domain domain domain");
      EXPECT_EQ(read->fields["space dimension"], "3");
      // Slab order: z is the fastest (first) axis, x the slowest.
      EXPECT_EQ(Numbers(read->fields["sizes"]), (std::vector<double>{double(dims.z), double(dims.y), double(dims.x)}));
      const double s = grid.voxel_size;
      EXPECT_EQ(Numbers(read->fields["space directions"]), (std::vector<double>{0, 0, s, 0, s, 0, s, 0, 0}));
      // The first sample sits at the center of voxel (0,0,0).
      for (int a = 0; a < 3; ++a) EXPECT_DOUBLE_EQ(read->first_center[a], grid.origin[a] + 0.5 * s);
      EXPECT_TRUE(SameVoxels(read->volume, volume));
    }
  }
}

// --- .raw + .raw.json ----------------------------------------------------------------------------

// The numbers of a JSON value: an array's elements or a single number (enough for our keys).
std::vector<double> JsonNumbers(const std::string& json, const std::string& key) {
  const size_t at = json.find("\"" + key + "\"");
  if (at == std::string::npos) return {};
  const size_t start = json.find(':', at) + 1;
  size_t stop = json.find_first_of(",}", start);
  if (json.find_first_not_of(" ", start) == json.find('[', start)) stop = json.find(']', start);
  return Numbers(json.substr(start, stop - start));
}

TEST(RawTest, RoundTripThroughTheSidecar) {
  const glm::uvec3 dims(37, 20, 9);
  const BitVolume volume = TestVolume(dims, 4);
  const Grid grid = TestGrid(dims);
  ScopedPath file("volume.raw");
  ASSERT_TRUE(io::WriteRaw(file.path, volume, grid).ok());
  const std::string json = ReadAll(file.path + ".json");
  const std::vector<double> d = JsonNumbers(json, "dims");
  ASSERT_EQ(d, (std::vector<double>{37, 20, 9})) << json;
  // %.17g round-trips doubles exactly.
  EXPECT_EQ(JsonNumbers(json, "origin"),
            (std::vector<double>{grid.origin.x, grid.origin.y, grid.origin.z}));
  EXPECT_EQ(JsonNumbers(json, "voxel_size"), std::vector<double>{grid.voxel_size});
  EXPECT_EQ(JsonNumbers(json, "solid_voxels"), std::vector<double>{double(volume.Count())});
  EXPECT_EQ(JsonNumbers(json, "empty"), std::vector<double>{0});
  EXPECT_EQ(JsonNumbers(json, "solid"), std::vector<double>{1});
  EXPECT_NE(json.find("\"order\": \"x-fastest\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"dtype\": \"uint8\""), std::string::npos) << json;

  std::string error;
  const BitVolume read = FromXFastest(ReadAll(file.path), glm::uvec3(d[0], d[1], d[2]), &error);
  EXPECT_EQ(error, "");
  EXPECT_TRUE(SameVoxels(read, volume));
}

// --- .png preview --------------------------------------------------------------------------------

struct Image {
  uint32_t width = 0, height = 0;
  std::vector<uint8_t> rgb;
  const uint8_t* at(uint32_t x, uint32_t y) const { return &rgb[(size_t(y) * width + x) * 3]; }
};

bool ReadPng(const std::string& path, Image* out) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str())) return false;
  image.format = PNG_FORMAT_RGB;
  out->width = image.width;
  out->height = image.height;
  out->rgb.resize(PNG_IMAGE_SIZE(image));
  return png_image_finish_read(&image, nullptr, out->rgb.data(), 0, nullptr) != 0;
}

bool Is(const uint8_t* px, const unsigned char (&rgb)[3]) { return std::memcmp(px, rgb, 3) == 0; }

TEST(PngPreviewTest, PanelsMatchProjectionsComputedHere) {
  const glm::uvec3 d(37, 20, 9);
  const BitVolume volume = TestVolume(d, 5);
  ScopedPath file("preview.png");
  ASSERT_TRUE(io::WritePngPreview(file.path, volume, TestGrid(d)).ok());
  Image image;
  ASSERT_TRUE(ReadPng(file.path, &image));
  // Layout from png_preview.h: scale = ceil(256 / 37) = 7.
  const uint32_t s = 7, col0 = d.x * s, row0 = d.y * s;
  ASSERT_EQ(image.width, (d.x + std::max(d.x, d.z)) * s + 2);
  ASSERT_EQ(image.height, (d.y + std::max(d.y, d.z)) * s + 2);
  const unsigned char white[3] = {255, 255, 255};
  for (uint32_t y = 0; y < image.height; ++y) {
    EXPECT_TRUE(Is(image.at(col0, y), white));
    EXPECT_TRUE(Is(image.at(col0 + 1, y), white));
  }

  // Front: along z from +z, columns x, rows y with +y up. The first hit from +z is the largest
  // solid z; nearer hits must be at least as bright as farther ones.
  std::map<uint32_t, std::pair<int, int>> red_by_depth;  // depth -> min, max red
  for (uint32_t py = 0; py < row0; ++py)
    for (uint32_t px = 0; px < col0; ++px) {
      const uint32_t x = px / s, y = d.y - 1 - py / s;
      int depth = -1;
      for (uint32_t z = d.z; z-- > 0 && depth < 0;)
        if (volume.Get(x, y, z)) depth = int(d.z - 1 - z);
      const uint8_t* pixel = image.at(px, py);
      ASSERT_EQ(Is(pixel, io::kPreviewEmptyRgb), depth < 0) << "front pixel " << px << "," << py;
      if (depth < 0) continue;
      auto [it, fresh] = red_by_depth.try_emplace(uint32_t(depth), pixel[0], pixel[0]);
      it->second.first = std::min<int>(it->second.first, pixel[0]);
      it->second.second = std::max<int>(it->second.second, pixel[0]);
    }
  ASSERT_GE(red_by_depth.size(), 2u);
  for (auto it = red_by_depth.begin(); std::next(it) != red_by_depth.end(); ++it)
    EXPECT_GT(it->second.first, std::next(it)->second.second) << "depth " << it->first;

  // Side: along x from -x, columns z, rows y with +y up.
  for (uint32_t py = 0; py < row0; ++py)
    for (uint32_t px = 0; px < d.z * s; ++px) {
      const uint32_t z = px / s, y = d.y - 1 - py / s;
      bool hit = false;
      for (uint32_t x = 0; x < d.x; ++x) hit = hit || volume.Get(x, y, z);
      ASSERT_EQ(Is(image.at(col0 + 2 + px, py), io::kPreviewEmptyRgb), !hit) << px << "," << py;
    }

  // Slice z = nz / 2 in the bottom-right cell, oriented like front.
  for (uint32_t py = 0; py < d.y * s; ++py)
    for (uint32_t px = 0; px < d.x * s; ++px) {
      const bool solid = volume.Get(px / s, d.y - 1 - py / s, d.z / 2);
      const uint8_t* pixel = image.at(col0 + 2 + px, row0 + 2 + py);
      ASSERT_TRUE(Is(pixel, solid ? io::kPreviewSliceRgb : io::kPreviewEmptyRgb)) << px << "," << py;
    }
}

TEST(PngPreviewTest, LongVolumeIsPooledAndKeepsThinFeatures) {
  const glm::uvec3 d(3000, 8, 8);
  BitVolume volume(d);
  volume.Set(1501, 5, 4);  // a lone voxel off its 3x3 block's first ray must survive pooling
  ScopedPath file("long.png");
  ASSERT_TRUE(io::WritePngPreview(file.path, volume, TestGrid(d)).ok());
  Image image;
  ASSERT_TRUE(ReadPng(file.path, &image));
  EXPECT_LE(image.width, 2048u);
  EXPECT_LE(image.height, 2048u);
  // k = 3 is the smallest pooling that fits: 1000 + 1000 + 2 columns, 3 + 3 + 2 rows.
  ASSERT_EQ(image.width, 2002u);
  ASSERT_EQ(image.height, 8u);
  int hits = 0;
  for (uint32_t py = 0; py < 3; ++py)
    for (uint32_t px = 0; px < 1000; ++px) hits += !Is(image.at(px, py), io::kPreviewEmptyRgb);
  EXPECT_EQ(hits, 1);
  EXPECT_FALSE(Is(image.at(1501 / 3, (8 - 1 - 5) / 3), io::kPreviewEmptyRgb));  // rows: +y up
}

// The preview as png_preview.h describes it, worked out voxel by voxel from the whole volume:
// the algorithm the writer had before it took slabs (whole-volume projections, then pooling),
// kept here as the reference for the streamed writer's bytes.
struct ReferencePanel {
  uint32_t width, height, range;
  bool slice;
  std::vector<uint32_t> depth;  // row-major, UINT32_MAX where the ray meets nothing
};

ReferencePanel Projection(uint32_t width, uint32_t height, uint32_t range, bool slice,
                          const std::function<int64_t(uint32_t col, uint32_t row)>& depth) {
  ReferencePanel p{width, height, range, slice, std::vector<uint32_t>(size_t(width) * height)};
  for (uint32_t row = 0; row < height; ++row)
    for (uint32_t col = 0; col < width; ++col) {
      const int64_t at = depth(col, row);
      p.depth[size_t(row) * width + col] = at < 0 ? UINT32_MAX : uint32_t(at);
    }
  return p;
}

ReferencePanel Pooled(const ReferencePanel& in, uint32_t k) {
  ReferencePanel out{(in.width + k - 1) / k, (in.height + k - 1) / k, in.range, in.slice, {}};
  out.depth.assign(size_t(out.width) * out.height, UINT32_MAX);
  for (uint32_t row = 0; row < in.height; ++row)
    for (uint32_t col = 0; col < in.width; ++col) {
      uint32_t& o = out.depth[size_t(row / k) * out.width + col / k];
      o = std::min(o, in.depth[size_t(row) * in.width + col]);
    }
  return out;
}

std::string ReferencePreviewPng(const BitVolume& v) {
  const glm::uvec3 d = v.dims();
  const uint32_t room = 2048 - 2, longest = std::max({d.x, d.y, d.z});
  auto cells = [&](uint32_t k) {
    auto n = [k](uint32_t axis) { return uint64_t((axis + k - 1) / k); };
    return std::max(n(d.x) + std::max(n(d.x), n(d.z)), n(d.y) + std::max(n(d.y), n(d.z)));
  };
  uint32_t scale = 1, k = 1;
  if (cells(1) <= room) {
    scale = std::clamp<uint32_t>((256 + longest - 1) / longest, 1, uint32_t(room / cells(1)));
  } else {
    while (cells(k) > room) ++k;
  }
  auto first = [](uint32_t n, const std::function<bool(uint32_t)>& solid) -> int64_t {
    for (uint32_t i = 0; i < n; ++i)
      if (solid(i)) return i;
    return -1;
  };
  const ReferencePanel front = Pooled(Projection(d.x, d.y, d.z, false, [&](uint32_t x, uint32_t row) {
    return first(d.z, [&](uint32_t i) { return v.Get(x, d.y - 1 - row, d.z - 1 - i); });
  }), k);
  const ReferencePanel side = Pooled(Projection(d.z, d.y, d.x, false, [&](uint32_t z, uint32_t row) {
    return first(d.x, [&](uint32_t x) { return v.Get(x, d.y - 1 - row, z); });
  }), k);
  const ReferencePanel top = Pooled(Projection(d.x, d.z, d.y, false, [&](uint32_t x, uint32_t z) {
    return first(d.y, [&](uint32_t i) { return v.Get(x, d.y - 1 - i, z); });
  }), k);
  const ReferencePanel slice = Pooled(Projection(d.x, d.y, 1, true, [&](uint32_t x, uint32_t row) {
    return v.Get(x, d.y - 1 - row, d.z / 2) ? 0 : -1;
  }), k);
  const uint32_t col0 = std::max(front.width, top.width) * scale;
  const uint32_t row0 = std::max(front.height, side.height) * scale;
  const uint32_t width = col0 + 2 + std::max(side.width, slice.width) * scale;
  const uint32_t height = row0 + 2 + std::max(top.height, slice.height) * scale;
  std::vector<uint8_t> rgb(size_t(width) * height * 3, 255);
  auto paint = [&](const ReferencePanel& p, uint32_t left, uint32_t top_row) {
    for (uint32_t row = 0; row < p.height * scale; ++row)
      for (uint32_t col = 0; col < p.width * scale; ++col) {
        const uint32_t depth = p.depth[size_t(row / scale) * p.width + col / scale];
        uint8_t* px = &rgb[(size_t(top_row + row) * width + left + col) * 3];
        if (depth == UINT32_MAX || p.slice) {
          std::memcpy(px, depth == UINT32_MAX ? io::kPreviewEmptyRgb : io::kPreviewSliceRgb, 3);
          continue;
        }
        const double b = 1.0 - 0.7 * (p.range > 1 ? double(depth) / (p.range - 1) : 0.0);
        const double full[3] = {255, 160, 50};
        for (int c = 0; c < 3; ++c) px[c] = uint8_t(full[c] * b + 0.5);
      }
  };
  paint(front, 0, 0);
  paint(side, col0 + 2, 0);
  paint(top, 0, row0 + 2);
  paint(slice, col0 + 2, row0 + 2);
  // Encoded as the writer encodes: libpng's simplified API, default settings.
  ScopedPath file("reference.png");
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  image.width = width;
  image.height = height;
  image.format = PNG_FORMAT_RGB;
  if (png_image_write_to_file(&image, file.path.c_str(), 0, rgb.data(), png_int_32(width * 3), nullptr) == 0)
    return "libpng failed: " + std::string(image.message);
  return ReadAll(file.path);
}

// Scaled (small), exact and pooled (k = 2 and 3) layouts, an empty volume and a single voxel.
TEST(PngPreviewTest, StreamedSlabsGiveTheBytesOfTheWholeVolumeAlgorithm) {
  struct Case {
    glm::uvec3 dims;
    uint32_t seed;  // 0: one lone voxel, which pooling must keep
  };
  for (const Case& c : {Case{{37, 20, 9}, 5}, Case{{1, 1, 1}, 6}, Case{{45, 70, 37}, 7},
                        Case{{300, 250, 200}, 8}, Case{{1100, 1000, 40}, 9}, Case{{3000, 8, 8}, 0}}) {
    const glm::uvec3 d = c.dims;
    SCOPED_TRACE(std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z));
    BitVolume volume(d);
    if (c.seed != 0) {
      volume = TestVolume(d, c.seed);
    } else {
      volume.Set(1501, 5, 4);
    }
    const std::string reference = ReferencePreviewPng(volume);
    ASSERT_EQ(reference.rfind("\x89PNG", 0), 0u) << reference;
    ScopedPath streamed("streamed.png"), whole("whole.png");
    StatusOr<io::PngPreviewStreamWriter> writer = io::PngPreviewStreamWriter::Create(streamed.path, TestGrid(d));
    ASSERT_TRUE(writer.ok()) << writer.status().ToString();
    ASSERT_TRUE(StreamSlabs(volume, *writer).ok());
    EXPECT_TRUE(ReadAll(streamed.path) == reference) << "streamed bytes differ from the reference";
    ASSERT_TRUE(io::WritePngPreview(whole.path, volume, TestGrid(d)).ok());
    EXPECT_TRUE(ReadAll(whole.path) == reference) << "whole-volume bytes differ from the reference";
  }
  const glm::uvec3 d(6, 5, 4);
  ScopedPath empty("empty.png");
  ASSERT_TRUE(io::WritePngPreview(empty.path, BitVolume(d), TestGrid(d)).ok());
  EXPECT_TRUE(ReadAll(empty.path) == ReferencePreviewPng(BitVolume(d)));
}

// --- format names, validation, failure paths -------------------------------------------------

TEST(VolumeFormatsTest, FormatFromPathIsCaseInsensitive) {
  EXPECT_EQ(io::FormatFromPath("out/Model.BINVOX").value(), io::VolumeFormat::kBinvox);
  EXPECT_EQ(io::FormatFromPath("a.b/m.Vox").value(), io::VolumeFormat::kVox);
  EXPECT_EQ(io::FormatFromPath("m.nrrd").value(), io::VolumeFormat::kNrrd);
  EXPECT_EQ(io::FormatFromPath("m.raw").value(), io::VolumeFormat::kRaw);
  EXPECT_EQ(io::FormatFromPath("m.PNG").value(), io::VolumeFormat::kPng);
  EXPECT_EQ(io::FormatFromPath("m.Vdb").value(), io::VolumeFormat::kVdb);
  EXPECT_EQ(io::FormatFromPath("m.NPY").value(), io::VolumeFormat::kNpy);
  EXPECT_EQ(io::FormatFromPath("m.npz").value(), io::VolumeFormat::kNpz);
}

TEST(VolumeFormatsTest, UnknownExtensionNamesItAndTheKnownOnes) {
  const StatusOr<io::VolumeFormat> format = io::FormatFromPath("dir/out.xyz");
  ASSERT_FALSE(format.ok());
  EXPECT_EQ(format.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(format.status().message().find(".xyz"), std::string::npos);
  EXPECT_NE(format.status().message().find(".binvox"), std::string::npos);
  EXPECT_EQ(io::FormatFromPath("dir.vox/noext").status().code(), StatusCode::kInvalidArgument);
}

TEST(VolumeFormatsTest, NamesAndExtensionsAgree) {
  for (const char* name : {"binvox", "vox", "nrrd", "raw", "png", "vdb", "npy", "npz"}) {
    StatusOr<io::VolumeFormat> format = io::ParseVolumeFormat(name);
    ASSERT_TRUE(format.ok()) << name;
    EXPECT_EQ(io::FormatExtension(*format), "." + std::string(name));
    EXPECT_EQ(io::FormatFromPath(std::string("x") + std::string(io::FormatExtension(*format))).value(),
              *format);
    EXPECT_EQ(io::FormatNeedsCubicGrid(*format), *format == io::VolumeFormat::kBinvox);
  }
  EXPECT_EQ(io::ParseVolumeFormat("obj").status().code(), StatusCode::kInvalidArgument);
}

constexpr io::VolumeFormat kAll[] = {io::VolumeFormat::kBinvox, io::VolumeFormat::kVox, io::VolumeFormat::kNrrd,
                                     io::VolumeFormat::kRaw,    io::VolumeFormat::kPng, io::VolumeFormat::kVdb,
                                     io::VolumeFormat::kNpy,    io::VolumeFormat::kNpz};

TEST(VolumeFormatsTest, BadVolumesAreRefusedAndWriteNothing) {
  const Grid grid = TestGrid(glm::uvec3(8));
  Grid zero_size = grid, empty = grid;
  zero_size.voxel_size = 0;
  empty.dims = {8, 0, 8};
  for (io::VolumeFormat format : kAll) {
    SCOPED_TRACE(std::string(io::FormatExtension(format)));
    ScopedPath file("bad" + std::string(io::FormatExtension(format)));
    EXPECT_EQ(io::WriteVolume(file.path, format, BitVolume(glm::uvec3(8, 8, 7)), grid).code(),
              StatusCode::kInvalidArgument);
    EXPECT_EQ(io::WriteVolume(file.path, format, BitVolume(grid.dims), zero_size).code(),
              StatusCode::kInvalidArgument);
    EXPECT_EQ(io::WriteVolume(file.path, format, BitVolume(empty.dims), empty).code(),
              StatusCode::kInvalidArgument);
    EXPECT_FALSE(Exists(file.path));
    EXPECT_FALSE(Exists(file.path + ".json"));
  }
}

TEST(VolumeFormatsTest, EveryFormatWritesThroughWriteVolume) {
  const Grid grid = TestGrid(glm::uvec3(8));
  const BitVolume volume = TestVolume(grid.dims, 6);
  for (io::VolumeFormat format : kAll) {
    SCOPED_TRACE(std::string(io::FormatExtension(format)));
    ScopedPath file("ok" + std::string(io::FormatExtension(format)));
    const Status status = io::WriteVolume(file.path, format, volume, grid);
    ASSERT_TRUE(status.ok()) << status.ToString();
    EXPECT_GT(ReadAll(file.path).size(), 0u);
  }
}

// Names in `dir` that start with `prefix` (the writers' temporaries start with the target's name).
std::vector<std::string> Leftovers(const std::string& dir, const std::string& prefix) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) == 0) names.push_back(name);
  }
  return names;
}

TEST(VolumeFormatsTest, UnwritablePathsFailNamingThePathAndLeaveNoFile) {
  const Grid grid = TestGrid(glm::uvec3(8));
  const BitVolume volume = TestVolume(grid.dims, 7);
  for (io::VolumeFormat format : kAll) {
    SCOPED_TRACE(std::string(io::FormatExtension(format)));
    const std::string missing =
        "/nonexistent_dir_for_test/x" + std::string(io::FormatExtension(format));
    const Status status = io::WriteVolume(missing, format, volume, grid);
    EXPECT_EQ(status.code(), StatusCode::kNotFound);
    EXPECT_NE(status.message().find(missing), std::string::npos) << status.message();

    // A directory in the way: everything is written, and only the final rename fails, so this
    // checks that the temporary is cleaned up.
    const std::string name =
        std::to_string(getpid()) + "_blocked" + std::string(io::FormatExtension(format));
    const std::string dir = ::testing::TempDir() + name;
    std::filesystem::create_directories(dir + "/inside");
    const Status blocked = io::WriteVolume(dir, format, volume, grid);
    EXPECT_FALSE(blocked.ok());
    EXPECT_NE(blocked.message().find(dir), std::string::npos) << blocked.message();
    EXPECT_TRUE(std::filesystem::is_directory(dir + "/inside"));
    const std::vector<std::string> left = Leftovers(::testing::TempDir(), name);
    EXPECT_EQ(left, std::vector<std::string>{name}) << "temporaries left behind";
    std::filesystem::remove_all(dir);
    std::remove((dir + ".json").c_str());
  }
}

// --- stream writers: slab by slab, without the volume ----------------------------------------

constexpr io::VolumeFormat kStreaming[] = {io::VolumeFormat::kBinvox, io::VolumeFormat::kNrrd,
                                           io::VolumeFormat::kNpy, io::VolumeFormat::kPng};

bool IsStreaming(io::VolumeFormat format) {
  return std::find(std::begin(kStreaming), std::end(kStreaming), format) != std::end(kStreaming);
}

TEST(VolumeFormatStreamTest, OnlyTheSlabOrderFormatsStream) {
  const Grid grid = TestGrid(glm::uvec3(8));
  for (io::VolumeFormat format : kAll) {
    SCOPED_TRACE(std::string(io::FormatExtension(format)));
    EXPECT_EQ(io::FormatStreams(format), IsStreaming(format));
    ScopedPath file("stream" + std::string(io::FormatExtension(format)));
    StatusOr<std::unique_ptr<io::VolumeStreamWriter>> writer =
        io::CreateStreamWriter(file.path, format, grid);
    EXPECT_EQ(writer.ok(), IsStreaming(format));
    if (!writer.ok()) {
      EXPECT_EQ(writer.status().code(), StatusCode::kInvalidArgument);
    }
    writer = InvalidArgument("dropped");  // an unfinished writer leaves nothing
    EXPECT_FALSE(Exists(file.path));
  }
}

TEST(VolumeFormatStreamTest, StreamedFilesAreTheFilesWriteVolumeWrites) {
  for (const glm::uvec3 dims : {glm::uvec3(24), glm::uvec3(45, 70, 37), glm::uvec3(1)}) {
    const Grid grid = TestGrid(dims);
    const BitVolume volume = TestVolume(dims, 10);
    for (io::VolumeFormat format : kStreaming) {
      if (io::FormatNeedsCubicGrid(format) && (dims.x != dims.y || dims.y != dims.z)) continue;
      SCOPED_TRACE(std::string(io::FormatExtension(format)) + " " + std::to_string(dims.x));
      ScopedPath whole("whole" + std::string(io::FormatExtension(format)));
      ScopedPath streamed("streamed" + std::string(io::FormatExtension(format)));
      ASSERT_TRUE(io::WriteVolume(whole.path, format, volume, grid).ok());
      StatusOr<std::unique_ptr<io::VolumeStreamWriter>> writer =
          io::CreateStreamWriter(streamed.path, format, grid);
      ASSERT_TRUE(writer.ok()) << writer.status().ToString();
      ASSERT_TRUE(StreamSlabs(volume, **writer).ok());
      EXPECT_TRUE(ReadAll(streamed.path) == ReadAll(whole.path));
    }
  }
}

TEST(VolumeFormatStreamTest, MisusedWritersRefuseWithInvalidArgumentAndLeaveNoFile) {
  const Grid grid = TestGrid(glm::uvec3(5));
  for (io::VolumeFormat format : kStreaming) {
    SCOPED_TRACE(std::string(io::FormatExtension(format)));
    const std::string name = std::to_string(getpid()) + "_misuse" + std::string(io::FormatExtension(format));
    const std::string path = ::testing::TempDir() + name;
    auto create = [&] {
      StatusOr<std::unique_ptr<io::VolumeStreamWriter>> writer = io::CreateStreamWriter(path, format, grid);
      EXPECT_TRUE(writer.ok()) << writer.status().ToString();
      return std::move(writer).value();
    };
    {
      std::unique_ptr<io::VolumeStreamWriter> writer = create();
      for (const glm::uvec3 wrong : {glm::uvec3(1, 5, 4), glm::uvec3(1, 4, 5), glm::uvec3(2, 5, 5),
                                     glm::uvec3(5, 5, 5), glm::uvec3(0)})
        EXPECT_EQ(writer->AddSlab(BitVolume(wrong)).code(), StatusCode::kInvalidArgument);
      for (int x = 0; x < 4; ++x) ASSERT_TRUE(writer->AddSlab(BitVolume(glm::uvec3(1, 5, 5))).ok());
      EXPECT_EQ(writer->Finish().code(), StatusCode::kInvalidArgument) << "a slab is missing";
      EXPECT_FALSE(Exists(path));
    }
    {
      std::unique_ptr<io::VolumeStreamWriter> writer = create();
      for (int x = 0; x < 5; ++x) ASSERT_TRUE(writer->AddSlab(BitVolume(glm::uvec3(1, 5, 5))).ok());
      EXPECT_EQ(writer->AddSlab(BitVolume(glm::uvec3(1, 5, 5))).code(), StatusCode::kInvalidArgument)
          << "one slab too many";
      EXPECT_FALSE(Exists(path));
    }
    EXPECT_EQ(Leftovers(::testing::TempDir(), name), std::vector<std::string>{}) << "temporaries left";
    // Create checks the grid before touching the disk.
    Grid empty = grid;
    empty.dims.y = 0;
    EXPECT_EQ(io::CreateStreamWriter(path, format, empty).status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(io::CreateStreamWriter("/nonexistent_dir_for_test/x", format, grid).status().code(),
              StatusCode::kNotFound);
    EXPECT_EQ(Leftovers(::testing::TempDir(), name), std::vector<std::string>{});
  }
}

}  // namespace
}  // namespace voxel::client
