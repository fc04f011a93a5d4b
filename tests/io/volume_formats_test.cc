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
#include <glm/vec4.hpp>
#include <glm/vector_relational.hpp>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "io/nrrd_writer.h"
#include "io/png_preview.h"
#include "io/raw_writer.h"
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

// --- .nrrd: header lines, then x-fastest bytes --------------------------------------------------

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

TEST(NrrdTest, RoundTripKeepsEveryVoxelAndThePlacement) {
  const glm::uvec3 dims(37, 20, 9);
  const BitVolume volume = TestVolume(dims, 3);
  const Grid grid = TestGrid(dims);
  ScopedPath file("volume.nrrd");
  ASSERT_TRUE(io::WriteNrrd(file.path, volume, grid).ok());
  const std::string bytes = ReadAll(file.path);
  ASSERT_EQ(bytes.rfind("NRRD0004\n", 0), 0u);
  const size_t end = bytes.find("\n\n");
  ASSERT_NE(end, std::string::npos);
  std::map<std::string, std::string> fields;
  size_t pos = bytes.find('\n') + 1;
  while (pos <= end) {
    const size_t eol = bytes.find('\n', pos);
    const std::string line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    if (line.empty() || line[0] == '#') continue;
    const size_t colon = line.find(": ");
    ASSERT_NE(colon, std::string::npos) << line;
    fields[line.substr(0, colon)] = line.substr(colon + 2);
  }
  EXPECT_EQ(fields["type"], "uint8");
  EXPECT_EQ(fields["dimension"], "3");
  EXPECT_EQ(fields["encoding"], "raw");
  EXPECT_EQ(fields["kinds"], "domain domain domain");
  EXPECT_EQ(fields["space dimension"], "3");
  EXPECT_EQ(Numbers(fields["sizes"]), (std::vector<double>{37, 20, 9}));
  const double s = grid.voxel_size;
  EXPECT_EQ(Numbers(fields["space directions"]), (std::vector<double>{s, 0, 0, 0, s, 0, 0, 0, s}));
  // The first sample sits at the center of voxel (0,0,0).
  const std::vector<double> origin = Numbers(fields["space origin"]);
  ASSERT_EQ(origin.size(), 3u);
  for (int a = 0; a < 3; ++a) EXPECT_DOUBLE_EQ(origin[a], grid.origin[a] + 0.5 * s);

  std::string error;
  const BitVolume read = FromXFastest(std::string_view(bytes).substr(end + 2), dims, &error);
  EXPECT_EQ(error, "");
  EXPECT_TRUE(SameVoxels(read, volume));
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

}  // namespace
}  // namespace voxel::client
