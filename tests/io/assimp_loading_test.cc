#include "io/assimp_loading.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "io/mesh_loading.h"
#include "tests/support/shapes.h"

namespace voxel::client {
namespace {

// Files are written by the tests themselves, in formats simple enough to spell out here.
class AssimpLoadingTest : public ::testing::Test {
 protected:
  AssimpLoadingTest() : dir_(::testing::TempDir() + std::to_string(getpid()) + "_assimp_loading") {
    std::filesystem::create_directories(dir_);
  }
  ~AssimpLoadingTest() override { std::filesystem::remove_all(dir_); }

  std::string Write(const std::string& name, const std::string& contents) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << contents;
    return path;
  }

  std::filesystem::path dir_;
};

const Mesh& UnitCube() {
  static const Mesh cube = MakeBox(glm::dvec3(0.0), glm::dvec3(1.0));
  return cube;
}

using Corners = std::array<float, 9>;

// Triangles as position triples, each rotated to start at its smallest corner (keeping the
// winding), sorted: equal for two meshes that differ only in vertex order and sharing.
std::vector<Corners> TriangleSet(const Mesh& mesh) {
  std::vector<Corners> out;
  for (const glm::uvec3& t : mesh.triangles) {
    std::array<std::array<float, 3>, 3> c;
    for (int i = 0; i < 3; ++i) {
      const glm::vec3& p = mesh.positions[t[i]];
      c[i] = {p.x, p.y, p.z};
    }
    const int first = int(std::min_element(c.begin(), c.end()) - c.begin());
    Corners corners;
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) corners[3 * i + k] = c[(first + i) % 3][k];
    out.push_back(corners);
  }
  std::sort(out.begin(), out.end());
  return out;
}

Mesh LoadOk(const std::string& path) {
  StatusOr<Mesh> mesh = io::LoadWithAssimp(path);
  EXPECT_TRUE(mesh.ok()) << mesh.status().ToString();
  if (!mesh.ok()) return {};
  for (const glm::uvec3& t : mesh->triangles)
    for (int c = 0; c < 3; ++c) EXPECT_LT(t[c], mesh->positions.size());
  return std::move(mesh).value();
}

double SignedVolume(const Mesh& mesh) {
  double volume = 0.0;
  for (const glm::uvec3& t : mesh.triangles)
    volume +=
        glm::dot(glm::dvec3(mesh.positions[t.x]),
                 glm::cross(glm::dvec3(mesh.positions[t.y]), glm::dvec3(mesh.positions[t.z]))) /
        6.0;
  return volume;
}

template <typename T>
void Put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));  // little-endian, like the x86 and ARM hosts we run on
  out.append(bytes, sizeof(T));
}

std::string AsciiPly(const Mesh& mesh) {
  std::ostringstream s;
  s << "ply\nformat ascii 1.0\nelement vertex " << mesh.positions.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nelement face "
    << mesh.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const glm::vec3& p : mesh.positions) s << p.x << " " << p.y << " " << p.z << "\n";
  for (const glm::uvec3& t : mesh.triangles) s << "3 " << t.x << " " << t.y << " " << t.z << "\n";
  return s.str();
}

std::string BinaryPly(const Mesh& mesh) {
  std::string s = "ply\nformat binary_little_endian 1.0\nelement vertex " +
                  std::to_string(mesh.positions.size()) +
                  "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                  std::to_string(mesh.triangles.size()) +
                  "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const glm::vec3& p : mesh.positions)
    for (int k = 0; k < 3; ++k) Put(s, p[k]);
  for (const glm::uvec3& t : mesh.triangles) {
    Put(s, uint8_t(3));
    for (int c = 0; c < 3; ++c) Put(s, int32_t(t[c]));
  }
  return s;
}

std::string AsciiStl(const Mesh& mesh) {
  std::ostringstream s;
  s << "solid cube\n";
  for (const glm::uvec3& t : mesh.triangles) {
    s << "facet normal 0 0 0\nouter loop\n";
    for (int c = 0; c < 3; ++c) {
      const glm::vec3& p = mesh.positions[t[c]];
      s << "vertex " << p.x << " " << p.y << " " << p.z << "\n";
    }
    s << "endloop\nendfacet\n";
  }
  s << "endsolid cube\n";
  return s.str();
}

std::string BinaryStl(const Mesh& mesh) {
  std::string s(80, ' ');  // a header that does not start with "solid"
  s.replace(0, 6, "binary");
  Put(s, uint32_t(mesh.triangles.size()));
  for (const glm::uvec3& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) Put(s, 0.0f);  // normal
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) Put(s, mesh.positions[t[c]][k]);
    Put(s, uint16_t(0));
  }
  return s;
}

std::string Off(const Mesh& mesh) {
  std::ostringstream s;
  s << "OFF\n" << mesh.positions.size() << " " << mesh.triangles.size() << " 0\n";
  for (const glm::vec3& p : mesh.positions) s << p.x << " " << p.y << " " << p.z << "\n";
  for (const glm::uvec3& t : mesh.triangles) s << "3 " << t.x << " " << t.y << " " << t.z << "\n";
  return s.str();
}

std::string Base64(const std::string& bytes) {
  static const char kDigits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t n = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) n |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    if (i + 2 < bytes.size()) n |= uint32_t(uint8_t(bytes[i + 2]));
    out += kDigits[n >> 18 & 63];
    out += kDigits[n >> 12 & 63];
    out += i + 1 < bytes.size() ? kDigits[n >> 6 & 63] : '=';
    out += i + 2 < bytes.size() ? kDigits[n & 63] : '=';
  }
  return out;
}

// One glTF 2.0 buffer holding the mesh's positions, then its indices (both 4-byte aligned).
std::string GltfBuffer(const Mesh& mesh) {
  std::string buffer;
  for (const glm::vec3& p : mesh.positions)
    for (int k = 0; k < 3; ++k) Put(buffer, p[k]);
  for (const glm::uvec3& t : mesh.triangles)
    for (int c = 0; c < 3; ++c) Put(buffer, uint32_t(t[c]));
  return buffer;
}

// `nodes_json` is the "nodes" array; `scene_nodes` the root node list, e.g. "[0]".
// `buffer_uri` empty: the GLB's own binary chunk.
std::string GltfJson(const Mesh& mesh, const std::string& buffer_uri, const std::string& nodes_json,
                     const std::string& scene_nodes) {
  const size_t position_bytes = mesh.positions.size() * 12;
  const size_t index_bytes = mesh.triangles.size() * 12;
  const Box3 box = TriangleBounds(mesh);
  std::ostringstream s;
  s << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":)" << scene_nodes
    << R"(}],"nodes":)" << nodes_json
    << R"(,"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":4}]}],)"
    << R"("buffers":[{"byteLength":)" << position_bytes + index_bytes
    << (buffer_uri.empty() ? "" : R"(,"uri":")" + buffer_uri + "\"") << "}],"
    << R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":)" << position_bytes
    << R"(,"target":34962},{"buffer":0,"byteOffset":)" << position_bytes << R"(,"byteLength":)"
    << index_bytes << R"(,"target":34963}],)"
    << R"("accessors":[{"bufferView":0,"componentType":5126,"count":)" << mesh.positions.size()
    << R"(,"type":"VEC3","min":[)" << box.min.x << "," << box.min.y << "," << box.min.z
    << R"(],"max":[)" << box.max.x << "," << box.max.y << "," << box.max.z << "]},"
    << R"({"bufferView":1,"componentType":5125,"count":)" << mesh.triangles.size() * 3
    << R"(,"type":"SCALAR"}]})";
  return s.str();
}

const char kOneNode[] = R"([{"mesh":0}])";

std::string EmbeddedGltf(const Mesh& mesh, const std::string& nodes = kOneNode,
                         const std::string& scene_nodes = "[0]") {
  return GltfJson(mesh, "data:application/octet-stream;base64," + Base64(GltfBuffer(mesh)), nodes,
                  scene_nodes);
}

std::string Glb(const Mesh& mesh) {
  std::string json = GltfJson(mesh, "", kOneNode, "[0]");
  while (json.size() % 4 != 0) json += ' ';
  std::string bin = GltfBuffer(mesh);  // already a multiple of 4 bytes
  std::string out;
  Put(out, uint32_t(0x46546C67));  // "glTF"
  Put(out, uint32_t(2));
  Put(out, uint32_t(12 + 8 + json.size() + 8 + bin.size()));
  Put(out, uint32_t(json.size()));
  Put(out, uint32_t(0x4E4F534A));  // "JSON"
  out += json;
  Put(out, uint32_t(bin.size()));
  Put(out, uint32_t(0x004E4942));  // "BIN\0"
  out += bin;
  return out;
}

TEST_F(AssimpLoadingTest, EveryFormatGivesTheCubesTriangles) {
  const struct {
    const char* name;
    std::string contents;
  } files[] = {
      {"ascii.ply", AsciiPly(UnitCube())}, {"binary.ply", BinaryPly(UnitCube())},
      {"ascii.stl", AsciiStl(UnitCube())}, {"binary.stl", BinaryStl(UnitCube())},
      {"cube.off", Off(UnitCube())},       {"embedded.gltf", EmbeddedGltf(UnitCube())},
      {"binary.glb", Glb(UnitCube())},
  };
  const std::vector<Corners> expected = TriangleSet(UnitCube());
  for (const auto& file : files) {
    SCOPED_TRACE(file.name);
    const Mesh mesh = LoadOk(Write(file.name, file.contents));
    EXPECT_EQ(mesh.triangles.size(), 12u);
    EXPECT_EQ(TriangleSet(mesh), expected);  // same corners, same winding
  }
}

TEST_F(AssimpLoadingTest, PolygonsAreTriangulatedKeepingTheSurface) {
  // The cube as six quads: either diagonal is right, so check what any split must keep.
  const std::string off =
      "OFF\n8 6 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n"
      "4 0 2 3 1\n4 4 5 7 6\n4 0 1 5 4\n4 2 6 7 3\n4 0 4 6 2\n4 1 3 7 5\n";
  const Mesh mesh = LoadOk(Write("quads.off", off));
  EXPECT_EQ(mesh.triangles.size(), 12u);
  EXPECT_NEAR(SignedVolume(mesh), 1.0, 1e-6);  // closed and oriented outward
  const Box3 box = TriangleBounds(mesh);
  EXPECT_EQ(box.min, glm::dvec3(0.0));
  EXPECT_EQ(box.max, glm::dvec3(1.0));
}

TEST_F(AssimpLoadingTest, NodeTransformsAccumulateAndInstancesRepeat) {
  // The cube at the origin, and again under a parent at x=10 whose child moves it by y=5.
  const std::string nodes =
      R"([{"mesh":0},{"translation":[10,0,0],"children":[2]},{"mesh":0,"translation":[0,5,0]}])";
  const Mesh mesh = LoadOk(Write("instanced.gltf", EmbeddedGltf(UnitCube(), nodes, "[0,1]")));
  EXPECT_EQ(mesh.triangles.size(), 24u);
  const Box3 box = TriangleBounds(mesh);
  EXPECT_EQ(box.min, glm::dvec3(0.0));
  EXPECT_EQ(box.max, glm::dvec3(11.0, 6.0, 1.0));
  Mesh expected = UnitCube();
  AppendMesh(expected, MakeBox(glm::dvec3(10, 5, 0), glm::dvec3(11, 6, 1)));
  EXPECT_EQ(TriangleSet(mesh), TriangleSet(expected));
}

TEST_F(AssimpLoadingTest, ColladaKeepsTheFilesAxes) {
  // Z_UP would make Assimp rotate the scene to Y up; the voxel axes must be the file's own.
  const std::string dae = R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries><geometry id="tri"><mesh>
    <source id="pos"><float_array id="pos-array" count="9">0 0 0 1 0 0 0 0 2</float_array>
      <technique_common><accessor source="#pos-array" count="3" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="vtx"><input semantic="POSITION" source="#pos"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#vtx" offset="0"/><p>0 1 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="scene"><node id="n">
    <instance_geometry url="#tri"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
)";
  const Mesh mesh = LoadOk(Write("z_up.dae", dae));
  ASSERT_EQ(mesh.triangles.size(), 1u);
  const Box3 box = TriangleBounds(mesh);
  EXPECT_EQ(box.min, glm::dvec3(0.0));
  EXPECT_EQ(box.max, glm::dvec3(1.0, 0.0, 2.0));
}

// A glTF whose only primitive has `mode` (0 points, 1 lines) over the cube's index buffer.
std::string PrimitiveGltf(int mode) {
  std::string json = EmbeddedGltf(UnitCube());
  const std::string triangles = R"("mode":4)";
  json.replace(json.find(triangles), triangles.size(), R"("mode":)" + std::to_string(mode));
  return json;
}

TEST_F(AssimpLoadingTest, PointsAndLinesAreSkippedAndCounted) {
  StatusOr<Mesh> points = io::LoadWithAssimp(Write("points.gltf", PrimitiveGltf(0)));
  ASSERT_FALSE(points.ok());
  EXPECT_EQ(points.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(points.status().message().find("no triangles (36 points and 0 lines skipped)"),
            std::string::npos)
      << points.status().message();

  StatusOr<Mesh> lines = io::LoadWithAssimp(Write("lines.gltf", PrimitiveGltf(1)));
  ASSERT_FALSE(lines.ok());
  EXPECT_NE(lines.status().message().find("no triangles (0 points and 18 lines skipped)"),
            std::string::npos)
      << lines.status().message();
}

TEST_F(AssimpLoadingTest, MissingFileIsNotFound) {
  const std::string path = (dir_ / "no_such_mesh.ply").string();
  StatusOr<Mesh> mesh = io::LoadWithAssimp(path);
  ASSERT_FALSE(mesh.ok());
  EXPECT_EQ(mesh.status().code(), StatusCode::kNotFound);
  EXPECT_NE(mesh.status().message().find(path), std::string::npos);
  EXPECT_EQ(io::LoadMesh(path).status().code(), StatusCode::kNotFound);
}

TEST_F(AssimpLoadingTest, GarbageIsInvalidArgumentNamingTheFile) {
  std::string garbage(4096, '\0');
  uint32_t state = 12345;
  for (char& c : garbage) {
    state = state * 1664525u + 1013904223u;
    c = char(state >> 24);
  }
  for (const char* name :
       {"garbage.ply", "garbage.stl", "garbage.glb", "garbage.gltf", "garbage.fbx", "garbage.dae",
        "garbage.3ds", "garbage.off", "empty.ply"}) {
    SCOPED_TRACE(name);
    const std::string path = Write(name, std::string(name) == "empty.ply" ? "" : garbage);
    StatusOr<Mesh> mesh = io::LoadWithAssimp(path);
    ASSERT_FALSE(mesh.ok());
    EXPECT_EQ(mesh.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(mesh.status().message().find(path), std::string::npos) << mesh.status().message();
  }
  EXPECT_EQ(io::LoadWithAssimp(dir_.string()).status().code(), StatusCode::kInvalidArgument);
}

// Files of every format we can write here, for the hostile-input tests.
std::vector<std::pair<std::string, std::string>> AllFormats() {
  return {{"cut.ply", AsciiPly(UnitCube())}, {"cut_binary.ply", BinaryPly(UnitCube())},
          {"cut.stl", AsciiStl(UnitCube())}, {"cut_binary.stl", BinaryStl(UnitCube())},
          {"cut.off", Off(UnitCube())},      {"cut.gltf", EmbeddedGltf(UnitCube())},
          {"cut.glb", Glb(UnitCube())}};
}

// A clean outcome is all that is asked: some broken files still hold triangles.
void ExpectCleanOutcome(const StatusOr<Mesh>& mesh, const std::string& what) {
  if (mesh.ok()) {
    for (const glm::uvec3& t : mesh->triangles)
      for (int c = 0; c < 3; ++c) ASSERT_LT(t[c], mesh->positions.size()) << what;
  } else {
    EXPECT_EQ(mesh.status().code(), StatusCode::kInvalidArgument) << what;
  }
}

// Before the checks in assimp_hazards, Assimp hung on most PLY prefixes and aborted on some.
TEST_F(AssimpLoadingTest, EveryTruncatedPrefixFailsCleanly) {
  for (const auto& [name, bytes] : AllFormats())
    for (size_t n = 0; n < bytes.size(); ++n)
      ExpectCleanOutcome(io::LoadWithAssimp(Write(name, bytes.substr(0, n))),
                         name + " cut at " + std::to_string(n));
}

// Collada is left out: Assimp 5.2.5 still hangs or crashes on some corrupted .dae files.
TEST_F(AssimpLoadingTest, CorruptedBytesFailCleanly) {
  uint32_t state = 2024;
  auto next = [&state] { return state = state * 1664525u + 1013904223u; };
  for (const auto& [name, bytes] : AllFormats())
    for (int variant = 0; variant < 150; ++variant) {
      std::string broken = bytes;
      for (uint32_t k = next() % 4 + 1; k > 0; --k) {
        const uint32_t r = next();
        broken[(r >> 8) % broken.size()] =
            (r & 1) ? char(next() >> 24) : "0123456789-.e \n"[r % 15];
      }
      ExpectCleanOutcome(io::LoadWithAssimp(Write(name, broken)),
                         name + " variant " + std::to_string(variant));
    }
}

void ExpectRejected(const StatusOr<Mesh>& mesh, const std::string& needle) {
  ASSERT_FALSE(mesh.ok());
  EXPECT_EQ(mesh.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(mesh.status().message().find(needle), std::string::npos) << mesh.status().message();
}

TEST_F(AssimpLoadingTest, PlyHeaderWithoutEndHeaderLineIsRejected) {
  const std::string ply = AsciiPly(UnitCube());
  const size_t end = ply.find("end_header");
  ExpectRejected(io::LoadWithAssimp(Write("no_end.ply", ply.substr(0, end + 10))), "no end_header");
  // end_header followed by anything but a line end used to segfault (binary) or hang (ASCII).
  std::string glued = BinaryPly(UnitCube());
  glued[glued.find("end_header") + 10] = '5';
  ExpectRejected(io::LoadWithAssimp(Write("glued.ply", glued)), "no end_header");
}

TEST_F(AssimpLoadingTest, CountsBeyondTheFileAreRejectedBeforeAllocating) {
  // Assimp sized its arrays by these counts first: 4.7 GB for the PLY, 9 GB for the OFF.
  const std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 400000000\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n0000";
  ExpectRejected(io::LoadWithAssimp(Write("huge.ply", ply)), "declares more values");
  // 36 values (24 coordinates, 12 faces) cannot fit in 20 bytes.
  const std::string truncated = BinaryPly(UnitCube());
  ExpectRejected(
      io::LoadWithAssimp(Write("short.ply", truncated.substr(0, truncated.find("end_header") + 31))),
      "PLY data is truncated");
  const std::string off = "OFF\n400000000 300000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  ExpectRejected(io::LoadWithAssimp(Write("huge.off", off)), "declares 400000000 vertices");
}

TEST_F(AssimpLoadingTest, GlbChunkPastTheEndIsRejected) {
  std::string glb = Glb(UnitCube());
  glb[15] = char(0xDC);  // the JSON chunk's length, high byte: Assimp hung on it
  ExpectRejected(io::LoadWithAssimp(Write("long_chunk.glb", glb)), "runs past the end");
  ExpectRejected(io::LoadWithAssimp(Write("short.glb", Glb(UnitCube()).substr(0, 100))),
                 "the GLB header declares");
}

TEST_F(AssimpLoadingTest, PlyCutInsideTheVerticesDoesNotAbort) {
  // Assimp makes faces with no index from it, on which its Triangulate step asserted.
  const std::string ply = AsciiPly(UnitCube());
  ExpectCleanOutcome(io::LoadWithAssimp(Write("cut_in_vertices.ply", ply.substr(0, ply.find("1 0 0")))),
                     "cut in vertices");
}

TEST_F(AssimpLoadingTest, LoadMeshDispatchesByExtensionIgnoringCase) {
  const Mesh mesh = [&] {
    StatusOr<Mesh> m = io::LoadMesh(Write("UPPER.STL", BinaryStl(UnitCube())));
    EXPECT_TRUE(m.ok()) << m.status().ToString();
    return m.ok() ? std::move(m).value() : Mesh{};
  }();
  EXPECT_EQ(TriangleSet(mesh), TriangleSet(UnitCube()));

  StatusOr<Mesh> unknown = io::LoadMesh(Write("cube.xyz", "whatever"));
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(unknown.status().message().find("unsupported mesh format '.xyz' (known: .obj .ply"),
            std::string::npos)
      << unknown.status().message();
}

TEST(IsMeshPathTest, KnowsEveryListedExtensionInAnyCase) {
  for (const char* path : {"a.obj", "a.ply", "a.stl", "a.off", "a.gltf", "a.glb", "a.fbx", "a.dae",
                           "a.3ds", "a.drc", "dir/A.PLY", "x.y/Mesh.GlB"})
    EXPECT_TRUE(io::IsMeshPath(path)) << path;
  for (const char* path : {"a.xyz", "a", "obj", "a.obj.txt", "dir.obj/readme", "a.", ".hidden"})
    EXPECT_FALSE(io::IsMeshPath(path)) << path;
  // The list holds exactly the accepted extensions.
  std::istringstream list{std::string(io::MeshExtensionsList())};
  int count = 0;
  for (std::string ext; list >> ext; ++count) EXPECT_TRUE(io::IsMeshPath("m" + ext)) << ext;
  EXPECT_EQ(count, 10);
}

}  // namespace
}  // namespace voxel::client
