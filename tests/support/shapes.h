// Procedural meshes for tests and benchmarks. Every closed shape is oriented outward
// (counter-clockwise seen from outside), so its signed volume is positive.
#pragma once

#include <cstdint>

#include <glm/vec3.hpp>

#include "common/mesh.h"
#include "common/uv_sphere.h"  // MakeUvSphere

namespace voxel {

// 8 shared vertices, 12 triangles; triangles 2f and 2f+1 form face f (see BoxFace).
Mesh MakeBox(const glm::dvec3& min, const glm::dvec3& max);

enum class BoxFace : int { kMinX = 0, kMaxX, kMinY, kMaxY, kMinZ, kMaxZ };

// The box less one face (2 triangles): an open cube with a square hole.
Mesh MakeBoxWithoutFace(const glm::dvec3& min, const glm::dvec3& max, BoxFace face);

// Axis along z; `segments` around the axis, `sides` around the tube (both >= 3).
// 2 * segments * sides triangles.
Mesh MakeTorus(const glm::dvec3& center, double major_radius, double minor_radius,
               uint32_t segments, uint32_t sides);

// Subdivided icosahedron: 20 * 4^subdivisions triangles, all of nearly equal size.
Mesh MakeIcosphere(const glm::dvec3& center, double radius, uint32_t subdivisions);

// Appends `part` to `into`, offsetting its indices.
void AppendMesh(Mesh& into, const Mesh& part);

// Gives every triangle its own three vertices (a triangle soup, as many exporters write it).
Mesh Unweld(const Mesh& mesh);

// Drops the triangles whose index is in [first, first + count).
Mesh RemoveTriangles(const Mesh& mesh, uint32_t first, uint32_t count);

}  // namespace voxel
