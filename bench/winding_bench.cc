// winding_bench MESH [options]: builds gpu::FastWindingNumber over the whole mesh as one group,
// then times exact and fast evaluation at random points in the mesh's box (and, separately, near
// its surface) and prints build ms, us per evaluation, the error against the exact sum and the
// process's peak RSS. --help lists the options.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include "gpu/parallel_for.h"
#include "gpu/winding/fast_winding_number.h"
#include "io/mesh_loading.h"

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// Peak resident set of this process so far, in MiB (Linux reports ru_maxrss in KiB).
double PeakRssMib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_maxrss) / 1024.0;
}

struct Errors {
  double max = 0.0, mean = 0.0;
};

Errors Compare(const std::vector<double>& fast, const std::vector<double>& exact) {
  Errors e;
  for (size_t i = 0; i < exact.size(); ++i) {
    const double d = std::abs(fast[i] - exact[i]);
    e.max = std::max(e.max, d);
    e.mean += d / double(exact.size());
  }
  return e;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace voxel;
  std::string path;
  size_t points = 200000, exact_points = 2000;
  uint64_t seed = 1;
  std::vector<unsigned> thread_counts{1, 2};
  gpu::WindingOptions options;
  CLI::App app("Fast winding numbers (gpu/winding) against the exact sum on one mesh");
  app.add_option("mesh", path, "mesh file (OBJ, Draco, or what Assimp reads)")->required();
  app.add_option("--points", points, "random points in the box for the fast timing");
  app.add_option("--exact-points", exact_points,
                 "the first N of them (and N near the surface) also summed exactly");
  app.add_option("--threads", thread_counts, "thread counts to time the batch with");
  app.add_option("--beta", options.beta, "far-field acceptance (|p - c| > beta * r)");
  app.add_option("--order", options.order, "expansion order (0 dipole .. 2)");
  app.add_option("--leaf", options.leaf_triangles, "triangles per leaf");
  app.add_option("--seed", seed, "random seed");
  CLI11_PARSE(app, argc, argv);

  StatusOr<Mesh> mesh = io::LoadMesh(path);
  if (!mesh.ok()) {
    std::fprintf(stderr, "%s\n", mesh.status().ToString().c_str());
    return 1;
  }
  std::vector<glm::dvec3> positions(mesh->positions.begin(), mesh->positions.end());
  const std::vector<glm::uvec3>& triangles = mesh->triangles;
  const Box3 box = TriangleBounds(*mesh);
  const glm::dvec3 size = box.Size();

  const Clock::time_point build_start = Clock::now();
  StatusOr<std::unique_ptr<gpu::FastWindingNumber>> built =
      gpu::FastWindingNumber::Create(positions, triangles, options);
  const double build_ms = 1e3 * Seconds(build_start);
  if (!built.ok()) {
    std::fprintf(stderr, "%s\n", built.status().ToString().c_str());
    return 1;
  }
  const gpu::FastWindingNumber& fwn = **built;

  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<glm::dvec3> box_points(points);
  for (glm::dvec3& p : box_points) p = box.min + size * glm::dvec3(unit(rng), unit(rng), unit(rng));
  // Near the surface: on random triangles, off them along the normal by +-1e-3, 1e-5 of the
  // box diagonal.
  std::vector<glm::dvec3> near_points;
  std::uniform_int_distribution<size_t> pick(0, triangles.size() - 1);
  const double diagonal = glm::length(size);
  while (near_points.size() < exact_points) {
    const glm::uvec3 t = triangles[pick(rng)];
    const glm::dvec3 a = positions[t.x], b = positions[t.y], c = positions[t.z];
    const glm::dvec3 n = glm::cross(b - a, c - a);
    if (glm::length(n) == 0.0) continue;
    double u = unit(rng), v = unit(rng);
    if (u + v > 1.0) u = 1.0 - u, v = 1.0 - v;
    const double offsets[] = {1e-3, -1e-3, 1e-5, -1e-5};
    near_points.push_back(a + u * (b - a) + v * (c - a) +
                          offsets[near_points.size() % 4] * diagonal * glm::normalize(n));
  }

  const size_t checked = std::min(exact_points, box_points.size());
  std::vector<double> exact_box(checked), exact_near(near_points.size());
  const Clock::time_point exact_start = Clock::now();
  for (size_t i = 0; i < checked; ++i)
    exact_box[i] = gpu::ExactWindingNumber(positions, triangles, box_points[i]);
  const double exact_us = 1e6 * Seconds(exact_start) / double(std::max<size_t>(1, checked));
  for (size_t i = 0; i < near_points.size(); ++i)
    exact_near[i] = gpu::ExactWindingNumber(positions, triangles, near_points[i]);

  std::vector<double> fast_box(box_points.size()), fast_near(near_points.size());
  fwn.EvaluateBatch(near_points, fast_near, 1);
  std::printf(
      "%s: %zu triangles (%zu kept), %zu nodes, %.1f MiB tree; beta %.2f, order %d, "
      "leaf %u\n",
      path.c_str(), triangles.size(), fwn.triangle_count(), fwn.node_count(),
      double(fwn.memory_bytes()) / (1 << 20), options.beta, options.order, options.leaf_triangles);
  std::printf("build %.1f ms; exact %.1f us/eval (1 thread, %zu points)\n", build_ms, exact_us,
              checked);
  for (unsigned threads : thread_counts) {
    const Clock::time_point start = Clock::now();
    fwn.EvaluateBatch(box_points, fast_box, threads);
    const double us = 1e6 * Seconds(start) / double(std::max<size_t>(1, box_points.size()));
    std::printf("fast %u thread%s: %.3f us/eval (%zu box points, %.0f evaluations/s)\n", threads,
                threads == 1 ? "" : "s", us, box_points.size(), 1e6 / us);
  }
  // The same points in the order voxel centers come in (x-major cells of a 64^3 grid): nearby
  // points walk nearly the same nodes, so the tree stays in cache.
  std::vector<glm::dvec3> ordered = box_points;
  auto cell = [&](const glm::dvec3& p) {
    const glm::dvec3 q = glm::clamp((p - box.min) / glm::max(size, glm::dvec3(1e-300)), 0.0, 0.999);
    return (uint32_t(q.x * 64) * 64 + uint32_t(q.y * 64)) * 64 + uint32_t(q.z * 64);
  };
  std::sort(ordered.begin(), ordered.end(),
            [&](const glm::dvec3& a, const glm::dvec3& b) { return cell(a) < cell(b); });
  std::vector<double> ordered_out(ordered.size());
  const Clock::time_point ordered_start = Clock::now();
  fwn.EvaluateBatch(ordered, ordered_out, 1);
  std::printf("fast 1 thread, the points in grid order: %.3f us/eval\n",
              1e6 * Seconds(ordered_start) / double(std::max<size_t>(1, ordered.size())));

  fast_box.resize(checked);
  const Errors in_box = Compare(fast_box, exact_box), near = Compare(fast_near, exact_near);
  std::printf("max |fast - exact|: box %.3g (mean %.3g), near surface %.3g (mean %.3g)\n",
              in_box.max, in_box.mean, near.max, near.mean);
  std::printf("evaluations counted %llu; peak RSS %.1f MiB\n",
              static_cast<unsigned long long>(fwn.evaluations()), PeakRssMib());
  return 0;
}
