#include "gpu/winding/fast_winding_number.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <string>

#include <glm/geometric.hpp>

#include "gpu/parallel_for.h"

namespace voxel::gpu {

// The traversal reads one of these per visited node (32 bytes, so the tree's tests stay in
// cache: 24k nodes for 69k triangles take 0.8 MB) and the node's Expansion only when it is far.
// Float center and radius are exact for the moments, which are taken about the rounded values.
struct alignas(32) FastWindingNumber::Node {
  glm::vec3 center{0.0f};    // middle of the node's box: any center works, this one keeps r small
  float far_squared = 0.0f;  // (beta * r)^2 rounded up, r = distance to the farthest vertex
  float radius = 1.0f;       // r (> 0)
  uint32_t first = 0;        // leaf: first triangle (into corners_ / 3); inner: right child
  uint32_t count = 0;        // leaf: its triangles (>= 1); inner: 0 (the left child is next)
};

// 4 pi w_node(p) = sum over orders k of P_k(u) (r / rho)^(k+2), u = (c - p) / rho, rho = |c - p|:
// P_k a homogeneous polynomial of degree k + 1 (monomials in the order of kMonomials below), its
// coefficients made dimensionless by r^(k+2). Float: their rounding (1e-7 of a node's share) is
// far below the truncation error, they cannot overflow once scaled, and they take half the memory.
struct FastWindingNumber::Expansion {
  float p1[3] = {};
  float p2[6] = {};
  float p3[10] = {};
  float p4[15] = {};
};

namespace {

constexpr double kFourPi = 4.0 * std::numbers::pi;
constexpr int kStackSize = 96;  // tree depth <= log2(2^32) + 1 (median splits); DFS needs depth + 1

// Exponents (of x, y, z) of the monomials of degree 2, 3, 4, in the order Far multiplies them.
constexpr int kMonomials2[6][3] = {{2, 0, 0}, {0, 2, 0}, {0, 0, 2},
                                   {1, 1, 0}, {1, 0, 1}, {0, 1, 1}};
constexpr int kMonomials3[10][3] = {{3, 0, 0}, {0, 3, 0}, {0, 0, 3}, {2, 1, 0}, {2, 0, 1},
                                    {1, 2, 0}, {0, 2, 1}, {1, 0, 2}, {0, 1, 2}, {1, 1, 1}};
constexpr int kMonomials4[15][3] = {{4, 0, 0}, {0, 4, 0}, {0, 0, 4}, {3, 1, 0}, {3, 0, 1},
                                    {1, 3, 0}, {0, 3, 1}, {1, 0, 3}, {0, 1, 3}, {2, 2, 0},
                                    {2, 0, 2}, {0, 2, 2}, {2, 1, 1}, {1, 2, 1}, {1, 1, 2}};

// The area-weighted normal moments about the node's center c, d = x - c, a n = a triangle's area
// times its unit normal:  N_i = sum a n_i,  M_ij = sum a n_i mean(d_j),
// Q_ijk = sum a n_i mean(d_j d_k),  C_ijkl = sum a n_i mean(d_j d_k d_l)  (means over each
// triangle, exact for triangles).
struct Moments {
  double n[3] = {};
  double m[3][3] = {};
  double q[3][3][3] = {};
  double c[3][3][3][3] = {};
};

// coefficients[slot of monomial] = sum of T(i1..iD) over the index tuples with its exponents:
// the polynomial T_{i1..iD} u_i1 .. u_iD in monomials. T need not be symmetric.
template <int D, int K, typename Tensor, typename T>
void SetPolynomial(const int (&monomials)[K][3], Tensor tensor, T (&coefficients)[K]) {
  constexpr int kTuples = D == 2 ? 9 : D == 3 ? 27 : 81;
  static const auto slots = [&monomials] {  // tuple -> monomial slot, once
    std::array<int, kTuples> slot{};
    for (int t = 0; t < kTuples; ++t) {
      int exponent[3] = {0, 0, 0};
      for (int d = 0, rest = t; d < D; ++d, rest /= 3) ++exponent[rest % 3];
      for (int k = 0; k < K; ++k)
        if (monomials[k][0] == exponent[0] && monomials[k][1] == exponent[1] &&
            monomials[k][2] == exponent[2])
          slot[size_t(t)] = k;
    }
    return slot;
  }();
  double sum[K] = {};
  for (int t = 0; t < kTuples; ++t) {
    int index[D];
    for (int d = 0, rest = t; d < D; ++d, rest /= 3) index[d] = rest % 3;
    sum[slots[size_t(t)]] += tensor(index);
  }
  for (int k = 0; k < K; ++k) coefficients[k] = T(sum[k]);
}

// The Taylor expansion of the kernel K(r) = r / |r|^3 (4 pi w = sum of integrals of n . K(x - p))
// about r0 = c - p, in d = x - c, contracted with the moments:
//   order 0:  N_i K_i                  = N . u / rho^2
//   order 1:  M_ij dK_i/dr_j           = (tr M - 3 M_ij u_i u_j) / rho^3
//   order 2:  Q_ijk d2K_i/dr_j dr_k / 2 = (-3/2 v_i u_i + 15/2 Q_ijk u_i u_j u_k) / rho^4,
//             v_i = 2 sum_j Q_jji + sum_j Q_ijj
//   order 3:  C_ijkl d3K_i / 6         = (-3/2 c0 + 15/2 S_ij u_i u_j
//                                          - 35/2 C_ijkl u_i u_j u_k u_l) / rho^5,
//             c0 = sum C_iijj,  S_kl = sum_i C_iikl + sum_j C_kjjl
// from dK_i/dr_j = delta_ij / rho^3 - 3 r_i r_j / rho^5 and its derivatives; lower-degree
// terms are lifted to degree k + 1 by |u|^2 = 1.
void SetExpansion(const Moments& mo, int order, double radius, auto& node) {
  const double s = 1.0 / radius;
  for (int i = 0; i < 3; ++i) node.p1[i] = float(mo.n[i] * s * s);
  if (order < 1) return;
  const double trace = mo.m[0][0] + mo.m[1][1] + mo.m[2][2];
  SetPolynomial<2>(
      kMonomials2,
      [&](const int* i) {
        return ((i[0] == i[1] ? trace : 0.0) - 3.0 * mo.m[i[0]][i[1]]) * s * s * s;
      },
      node.p2);
  if (order < 2) return;
  double v[3] = {};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) v[i] += 2.0 * mo.q[j][j][i] + mo.q[i][j][j];
  SetPolynomial<3>(
      kMonomials3,
      [&](const int* i) {
        return ((i[1] == i[2] ? -1.5 * v[i[0]] : 0.0) + 7.5 * mo.q[i[0]][i[1]][i[2]]) * s * s * s *
               s;
      },
      node.p3);
  if (order < 3) return;
  double c0 = 0.0, sym[3][3] = {};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      c0 += mo.c[i][i][j][j];
      for (int k = 0; k < 3; ++k) sym[j][k] += mo.c[i][i][j][k] + mo.c[j][i][i][k];
    }
  SetPolynomial<4>(
      kMonomials4,
      [&](const int* i) {
        const double pairs =
            i[2] == i[3] ? -1.5 * (i[0] == i[1] ? c0 : 0.0) + 7.5 * sym[i[0]][i[1]] : 0.0;
        return (pairs - 17.5 * mo.c[i[0]][i[1]][i[2]][i[3]]) * s * s * s * s * s;
      },
      node.p4);
}

// 4 pi times the node's contribution; r = c - p, d2 = |r|^2 > 0. Orders above the option's
// have zero coefficients.
double Far(const auto& node, double radius, const glm::dvec3& r, double d2) {
  const double inv = 1.0 / std::sqrt(d2);
  const double x = r.x * inv, y = r.y * inv, z = r.z * inv;
  const double xx = x * x, yy = y * y, zz = z * z, xy = x * y, xz = x * z, yz = y * z;
  const float* a = node.p1;
  const float* b = node.p2;
  const float* c = node.p3;
  const float* e = node.p4;
  const double p1 = a[0] * x + a[1] * y + a[2] * z;
  const double p2 = b[0] * xx + b[1] * yy + b[2] * zz + b[3] * xy + b[4] * xz + b[5] * yz;
  const double p3 = c[0] * xx * x + c[1] * yy * y + c[2] * zz * z + c[3] * xx * y + c[4] * xx * z +
                    c[5] * x * yy + c[6] * yy * z + c[7] * x * zz + c[8] * y * zz + c[9] * xy * z;
  const double p4 = e[0] * xx * xx + e[1] * yy * yy + e[2] * zz * zz + e[3] * xx * xy +
                    e[4] * xx * xz + e[5] * yy * xy + e[6] * yy * yz + e[7] * zz * xz +
                    e[8] * zz * yz + e[9] * xx * yy + e[10] * xx * zz + e[11] * yy * zz +
                    e[12] * xx * yz + e[13] * yy * xz + e[14] * zz * xy;
  const double t = radius * inv;  // < 1 / beta
  return (((p4 * t + p3) * t + p2) * t + p1) * (t * t);
}

bool Finite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

struct Triangle {
  glm::dvec3 corner[3];
  glm::dvec3 centroid;
  glm::dvec3 area_normal;  // a n = cross / 2
  double area;
};

// Adds one triangle's moments about `center` (up to the order needed). With e_v = corner - c,
// s = sum e_v and barycentric means mean(l_a l_b) = (1 + [a=b]) / 12,
// mean(l_a l_b l_c) = (1 + [a=b] + [b=c] + [a=c] + 2 [a=b=c]) / 60:
//   mean(d_j d_k) = (s_j s_k + sum_v e_vj e_vk) / 12
//   mean(d_j d_k d_l) = (s_j s_k s_l + sum_v (e_vj e_vk s_l + e_vj e_vl s_k + e_vk e_vl s_j)
//                        + 2 sum_v e_vj e_vk e_vl) / 60
void AddTriangle(const Triangle& tri, const glm::dvec3& center, int order, Moments& mo) {
  const glm::dvec3 an = tri.area_normal;
  const glm::dvec3 e[3] = {tri.corner[0] - center, tri.corner[1] - center, tri.corner[2] - center};
  const glm::dvec3 s = e[0] + e[1] + e[2];
  const glm::dvec3 mean = s / 3.0;
  for (int i = 0; i < 3; ++i) {
    mo.n[i] += an[i];
    for (int j = 0; j < 3; ++j) mo.m[i][j] += an[i] * mean[j];
  }
  if (order < 2) return;
  for (int j = 0; j < 3; ++j)
    for (int k = j; k < 3; ++k) {
      const double second =
          (s[j] * s[k] + e[0][j] * e[0][k] + e[1][j] * e[1][k] + e[2][j] * e[2][k]) / 12.0;
      for (int i = 0; i < 3; ++i) mo.q[i][j][k] += an[i] * second;
      if (order < 3) continue;
      for (int l = k; l < 3; ++l) {
        double third = s[j] * s[k] * s[l];
        for (const glm::dvec3& v : e)
          third += v[j] * v[k] * s[l] + v[j] * v[l] * s[k] + v[k] * v[l] * s[j] +
                   2.0 * v[j] * v[k] * v[l];
        for (int i = 0; i < 3; ++i) mo.c[i][j][k][l] += an[i] * third / 60.0;
      }
    }
}

// Fills the symmetric entries AddTriangle skipped (it writes j <= k <= l only).
void Symmetrize(Moments& mo) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) {
        int a[2] = {std::min(j, k), std::max(j, k)};
        mo.q[i][j][k] = mo.q[i][a[0]][a[1]];
        for (int l = 0; l < 3; ++l) {
          int b[3] = {j, k, l};
          std::sort(b, b + 3);
          mo.c[i][j][k][l] = mo.c[i][b[0]][b[1]][b[2]];
        }
      }
}

// parent += child's moments moved from the child's center to the parent's, delta = c_child -
// c_parent (d_parent = d_child + delta, expanded; the parallel-axis rule to third order):
//   M' = M + N delta,  Q'_ijk = Q_ijk + M_ij delta_k + M_ik delta_j + N_i delta_j delta_k,
//   C'_ijkl = C_ijkl + (Q_ijk delta_l + Q_ijl delta_k + Q_ikl delta_j)
//             + (M_ij delta_k delta_l + M_ik delta_j delta_l + M_il delta_j delta_k)
//             + N_i delta_j delta_k delta_l.
// Inner nodes get their moments this way, in O(1) each, instead of from all their triangles.
void AddShifted(const Moments& ch, const glm::dvec3& delta, int order, Moments& mo) {
  const double* e = &delta.x;
  for (int i = 0; i < 3; ++i) {
    mo.n[i] += ch.n[i];
    for (int j = 0; j < 3; ++j) {
      mo.m[i][j] += ch.m[i][j] + ch.n[i] * e[j];
      if (order < 2) continue;
      for (int k = 0; k < 3; ++k) {
        mo.q[i][j][k] +=
            ch.q[i][j][k] + ch.m[i][j] * e[k] + ch.m[i][k] * e[j] + ch.n[i] * e[j] * e[k];
        if (order < 3) continue;
        for (int l = 0; l < 3; ++l)
          mo.c[i][j][k][l] += ch.c[i][j][k][l] + ch.q[i][j][k] * e[l] + ch.q[i][j][l] * e[k] +
                              ch.q[i][k][l] * e[j] + ch.m[i][j] * e[k] * e[l] +
                              ch.m[i][k] * e[j] * e[l] + ch.m[i][l] * e[j] * e[k] +
                              ch.n[i] * e[j] * e[k] * e[l];
      }
    }
  }
}

}  // namespace

double TriangleSolidAngle(const glm::dvec3& a0, const glm::dvec3& b0, const glm::dvec3& c0,
                          const glm::dvec3& p) {
  const glm::dvec3 a = a0 - p, b = b0 - p, c = c0 - p;
  const double la = glm::length(a), lb = glm::length(b), lc = glm::length(c);
  const double numerator = glm::dot(a, glm::cross(b, c));
  const double denominator =
      la * lb * lc + glm::dot(a, b) * lc + glm::dot(b, c) * la + glm::dot(c, a) * lb;
  return 2.0 * std::atan2(numerator, denominator);  // atan2(0, 0) = 0: p on a vertex
}

double ExactWindingNumber(std::span<const glm::dvec3> positions,
                          std::span<const glm::uvec3> triangles, const glm::dvec3& p) {
  double sum = 0.0;
  for (size_t t = 0; t < triangles.size(); ++t) {
    const glm::uvec3& i = triangles[t];
    if (i.x >= positions.size() || i.y >= positions.size() || i.z >= positions.size()) {
      std::fprintf(stderr, "ExactWindingNumber: triangle %zu indexes past %zu positions\n", t,
                   positions.size());
      std::abort();
    }
    sum += TriangleSolidAngle(positions[i.x], positions[i.y], positions[i.z], p);
  }
  return sum / kFourPi;
}

FastWindingNumber::~FastWindingNumber() = default;

size_t FastWindingNumber::node_count() const { return nodes_.size(); }

size_t FastWindingNumber::memory_bytes() const {
  return sizeof(*this) + nodes_.capacity() * sizeof(Node) +
         expansions_.capacity() * sizeof(Expansion) + corners_.capacity() * sizeof(glm::dvec3);
}

StatusOr<std::unique_ptr<FastWindingNumber>> FastWindingNumber::Create(
    std::span<const glm::dvec3> positions, std::span<const glm::uvec3> triangles,
    const WindingOptions& options) {
  return Build(positions, triangles, options);
}

StatusOr<std::unique_ptr<FastWindingNumber>> FastWindingNumber::Create(
    std::span<const glm::vec3> positions, std::span<const glm::uvec3> triangles,
    const WindingOptions& options) {
  return Build(positions, triangles, options);
}

template <typename Vec>
StatusOr<std::unique_ptr<FastWindingNumber>> FastWindingNumber::Build(
    std::span<const Vec> positions, std::span<const glm::uvec3> triangles,
    const WindingOptions& options) {
  if (!(options.beta > 1.0) || !std::isfinite(options.beta))
    return InvalidArgument("winding beta must be a finite number > 1, got " +
                           std::to_string(options.beta));
  if (options.order < 0 || options.order > 3)
    return InvalidArgument("winding order must be 0 to 3, got " + std::to_string(options.order));
  if (options.leaf_triangles < 1) return InvalidArgument("winding leaf_triangles must be >= 1");
  if (triangles.size() >= (size_t(1) << 32) / 3)
    return InvalidArgument("winding: too many triangles (" + std::to_string(triangles.size()) +
                           ")");

  std::vector<Triangle> tris;
  tris.reserve(triangles.size());
  size_t dropped = 0;
  for (size_t t = 0; t < triangles.size(); ++t) {
    const glm::uvec3& i = triangles[t];
    if (i.x >= positions.size() || i.y >= positions.size() || i.z >= positions.size())
      return InvalidArgument("winding: triangle " + std::to_string(t) + " indexes past the " +
                             std::to_string(positions.size()) + " positions");
    Triangle tri;
    tri.corner[0] = glm::dvec3(positions[i.x]);
    tri.corner[1] = glm::dvec3(positions[i.y]);
    tri.corner[2] = glm::dvec3(positions[i.z]);
    if (!Finite(tri.corner[0]) || !Finite(tri.corner[1]) || !Finite(tri.corner[2]))
      return InvalidArgument("winding: triangle " + std::to_string(t) +
                             " uses a non-finite position");
    tri.area_normal =
        0.5 * glm::cross(tri.corner[1] - tri.corner[0], tri.corner[2] - tri.corner[0]);
    tri.area = glm::length(tri.area_normal);
    if (!(tri.area > 0.0)) {  // exactly degenerate (or underflowing): no solid angle
      ++dropped;
      continue;
    }
    tri.centroid = (tri.corner[0] + tri.corner[1] + tri.corner[2]) / 3.0;
    tris.push_back(tri);
  }

  auto fwn = std::unique_ptr<FastWindingNumber>(new FastWindingNumber());
  fwn->triangles_ = tris.size();
  fwn->dropped_ = dropped;
  if (tris.empty()) return fwn;

  std::vector<uint32_t> ids(tris.size());  // triangles, reordered into leaf order
  for (size_t t = 0; t < ids.size(); ++t) ids[t] = uint32_t(t);
  const size_t leaf = options.leaf_triangles;
  // The exact node count of the median splits below, so that the arrays are allocated once.
  auto count_nodes = [leaf](auto&& self, size_t n) -> size_t {
    return n <= leaf ? 1 : 1 + self(self, n / 2) + self(self, n - n / 2);
  };
  const size_t nodes = count_nodes(count_nodes, tris.size());
  fwn->nodes_.reserve(nodes);
  fwn->expansions_.reserve(nodes);

  // Depth-first, left child right after its parent; median splits along the longest axis of
  // the centroids' box keep the depth at log2(triangles / leaf) + 1.
  // Returns the node's index and its moments about its center (the parent moves them to its own).
  struct Built {
    uint32_t index;
    Moments moments;
  };
  auto build = [&](auto&& self, size_t begin, size_t end) -> Built {
    const uint32_t index = uint32_t(fwn->nodes_.size());
    fwn->nodes_.emplace_back();
    fwn->expansions_.emplace_back();

    glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-lo);  // centroids
    glm::dvec3 vlo(lo), vhi(hi);                                      // vertices
    for (size_t k = begin; k < end; ++k) {
      const Triangle& tri = tris[ids[k]];
      lo = glm::min(lo, tri.centroid);
      hi = glm::max(hi, tri.centroid);
      for (const glm::dvec3& v : tri.corner) {
        vlo = glm::min(vlo, v);
        vhi = glm::max(vhi, v);
      }
    }
    const glm::vec3 center_float(0.5 * (vlo + vhi));
    const glm::dvec3 center(center_float);
    double radius_squared = 0.0;
    for (size_t k = begin; k < end; ++k)
      for (const glm::dvec3& v : tris[ids[k]].corner)
        radius_squared = std::max(radius_squared, glm::dot(v - center, v - center));

    Built built{index, Moments()};
    Node node;
    node.center = center_float;
    const double far_squared = options.beta * options.beta * radius_squared;
    node.far_squared = float(far_squared);
    if (double(node.far_squared) < far_squared)
      node.far_squared = std::nextafter(node.far_squared, std::numeric_limits<float>::infinity());
    node.radius = float(std::sqrt(radius_squared));
    if (!(node.radius > 0.0f) || !std::isfinite(node.radius)) node.radius = 1.0f;  // underflow
    if (end - begin <= leaf) {
      node.first = uint32_t(begin);
      node.count = uint32_t(end - begin);
      for (size_t k = begin; k < end; ++k)
        AddTriangle(tris[ids[k]], center, options.order, built.moments);
      Symmetrize(built.moments);
    } else {
      const glm::dvec3 size = hi - lo;
      const int axis = size.x >= size.y && size.x >= size.z ? 0 : (size.y >= size.z ? 1 : 2);
      const size_t mid = begin + (end - begin) / 2;
      std::nth_element(ids.begin() + std::ptrdiff_t(begin), ids.begin() + std::ptrdiff_t(mid),
                       ids.begin() + std::ptrdiff_t(end), [&](uint32_t a, uint32_t b) {
                         return tris[a].centroid[axis] < tris[b].centroid[axis];
                       });
      {
        const Built left = self(self, begin, mid);
        AddShifted(left.moments, glm::dvec3(fwn->nodes_[left.index].center) - center, options.order,
                   built.moments);
      }
      const Built right = self(self, mid, end);
      AddShifted(right.moments, glm::dvec3(fwn->nodes_[right.index].center) - center, options.order,
                 built.moments);
      node.first = right.index;
      node.count = 0;
    }
    SetExpansion(built.moments, options.order, node.radius, fwn->expansions_[index]);
    fwn->nodes_[index] = node;
    return built;
  };
  build(build, 0, tris.size());

  fwn->corners_.reserve(3 * tris.size());
  for (uint32_t t : ids)
    for (const glm::dvec3& v : tris[t].corner) fwn->corners_.push_back(v);
  return fwn;
}

double FastWindingNumber::EvaluateUncounted(const glm::dvec3& p) const {
  if (nodes_.empty()) return 0.0;
  uint32_t stack[kStackSize];
  int top = 0;
  stack[top++] = 0;
  double sum = 0.0;
  while (top > 0) {
    const uint32_t index = stack[--top];
    const Node& node = nodes_[index];
    const glm::dvec3 r = glm::dvec3(node.center) - p;
    const double d2 = glm::dot(r, r);
    if (d2 > double(node.far_squared)) {
      sum += Far(expansions_[index], node.radius, r, d2);
    } else if (node.count > 0) {
      const glm::dvec3* c = &corners_[3 * size_t(node.first)];
      for (uint32_t t = 0; t < node.count; ++t, c += 3)
        sum += TriangleSolidAngle(c[0], c[1], c[2], p);
    } else {
      stack[top++] = node.first;  // right, visited after the left
      stack[top++] = index + 1;
    }
  }
  return sum / kFourPi;
}

double FastWindingNumber::Evaluate(const glm::dvec3& p) const {
  evaluations_.fetch_add(1, std::memory_order_relaxed);
  return EvaluateUncounted(p);
}

void FastWindingNumber::EvaluateBatch(std::span<const glm::dvec3> points, std::span<double> out,
                                      unsigned threads) const {
  if (out.size() != points.size()) {
    std::fprintf(stderr, "FastWindingNumber::EvaluateBatch: %zu points but %zu outputs\n",
                 points.size(), out.size());
    std::abort();
  }
  ParallelFor(points.size(), std::max(1u, threads), [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) out[i] = EvaluateUncounted(points[i]);
  });
  evaluations_.fetch_add(points.size(), std::memory_order_relaxed);
}

}  // namespace voxel::gpu
