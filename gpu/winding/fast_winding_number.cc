#include "gpu/winding/fast_winding_number.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <new>
#include <numbers>
#include <string>
#include <system_error>
#include <thread>
#include <utility>

#include <glm/geometric.hpp>

#if defined(__linux__)
#include <sys/mman.h>
#endif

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
// From this many triangles on, the build runs on two threads (the input pass in halves, the
// root's two subtrees at once); below, a thread costs more than it saves.
constexpr size_t kParallelTriangles = 16384;
constexpr int kStackSize = 96;  // tree depth <= log2(2^32) + 1 (median splits); DFS needs depth + 1

// Blocks of kHugeBlock and more (the tree's arrays, the build's scratch) get their own 2 MiB
// aligned mappings advised MADV_HUGEPAGE, so that Linux backs them with transparent huge pages
// where it can: on the 2-core VM the benchmarks ran on, each first touch of a 4 KiB page cost 5-10
// us, which for bun_zipper's 11 MiB (2,800 pages) was more than the rest of the build. Smaller
// blocks (small groups) come from operator new. The same scheme as common/huge_page_allocator.h,
// with a lower threshold (the rounding up to 2 MiB wastes at most half of a block).
constexpr size_t kHugePage = size_t(2) << 20;
constexpr size_t kHugeBlock = size_t(1) << 20;
constexpr std::align_val_t kBlockAlignment{64};

size_t Aligned(size_t bytes, size_t alignment) {
  return (bytes + alignment - 1) / alignment * alignment;
}

void* AllocateBlock(size_t bytes) {
#if defined(__linux__)
  if (bytes >= kHugeBlock) {
    const size_t rounded = Aligned(bytes, kHugePage);
    // One huge page more than needed, then the unaligned head and the tail given back.
    void* raw = mmap(nullptr, rounded + kHugePage, PROT_READ | PROT_WRITE,
                     MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED) throw std::bad_alloc();
    const uintptr_t start = reinterpret_cast<uintptr_t>(raw);
    const uintptr_t aligned = Aligned(start, kHugePage);
    if (aligned > start) munmap(raw, aligned - start);
    const uintptr_t tail = start + rounded + kHugePage - (aligned + rounded);
    if (tail > 0) munmap(reinterpret_cast<void*>(aligned + rounded), tail);
    void* block = reinterpret_cast<void*>(aligned);
    madvise(block, rounded, MADV_HUGEPAGE);  // advice only: failure just means small pages
    return block;
  }
#endif
  return ::operator new(std::max<size_t>(bytes, 1), kBlockAlignment);
}

void FreeBlock(void* block, size_t bytes) {
  if (block == nullptr) return;
#if defined(__linux__)
  if (bytes >= kHugeBlock) {
    munmap(block, Aligned(bytes, kHugePage));
    return;
  }
#endif
  ::operator delete(block, kBlockAlignment);
}

// The build's scratch block, freed when the build returns.
struct Scratch {
  explicit Scratch(size_t size) : bytes(size), block(AllocateBlock(size)) {}
  ~Scratch() { FreeBlock(block, bytes); }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  size_t bytes;
  void* block;
};

// a() on this thread and b() on a second one when `parallel` (and a thread can be had), else
// both here; returns when both are done, rethrowing what either threw.
template <typename A, typename B>
void RunBoth(bool parallel, A&& a, B&& b) {
  std::thread worker;
  std::exception_ptr failed;
  if (parallel) {
    try {
      worker = std::thread([&] {
        try {
          b();
        } catch (...) {
          failed = std::current_exception();
        }
      });
    } catch (const std::system_error&) {  // no thread to be had: this one does both
    }
  }
  if (!worker.joinable()) {
    a();
    b();
    return;
  }
  try {
    a();
  } catch (...) {
    worker.join();
    throw;
  }
  worker.join();
  if (failed) std::rethrow_exception(failed);
}

// Exponents (of x, y, z) of the monomials of degree 2, 3, 4, in the order Far multiplies them.
constexpr int kMonomials2[6][3] = {{2, 0, 0}, {0, 2, 0}, {0, 0, 2},
                                   {1, 1, 0}, {1, 0, 1}, {0, 1, 1}};
constexpr int kMonomials3[10][3] = {{3, 0, 0}, {0, 3, 0}, {0, 0, 3}, {2, 1, 0}, {2, 0, 1},
                                    {1, 2, 0}, {0, 2, 1}, {1, 0, 2}, {0, 1, 2}, {1, 1, 1}};
constexpr int kMonomials4[15][3] = {{4, 0, 0}, {0, 4, 0}, {0, 0, 4}, {3, 1, 0}, {3, 0, 1},
                                    {1, 3, 0}, {0, 3, 1}, {1, 0, 3}, {0, 1, 3}, {2, 2, 0},
                                    {2, 0, 2}, {0, 2, 2}, {2, 1, 1}, {1, 2, 1}, {1, 1, 2}};

// The packed index of the symmetric pair (j, k) and triple (j, k, l), in any order, and back.
constexpr int kPairOf[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
constexpr int kTripleOf[10][3] = {{0, 0, 0}, {0, 0, 1}, {0, 0, 2}, {0, 1, 1}, {0, 1, 2},
                                  {0, 2, 2}, {1, 1, 1}, {1, 1, 2}, {1, 2, 2}, {2, 2, 2}};
constexpr int kPair[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};
constexpr auto kTriple = [] {
  std::array<std::array<std::array<int, 3>, 3>, 3> triple{};
  for (int j = 0; j < 3; ++j)
    for (int k = 0; k < 3; ++k)
      for (int l = 0; l < 3; ++l) {
        int sorted[3] = {j, k, l};
        for (int a = 0; a < 2; ++a)
          for (int b = 0; b < 2 - a; ++b)
            if (sorted[b] > sorted[b + 1]) std::swap(sorted[b], sorted[b + 1]);
        for (int t = 0; t < 10; ++t)
          if (kTripleOf[t][0] == sorted[0] && kTripleOf[t][1] == sorted[1] &&
              kTripleOf[t][2] == sorted[2])
            triple[j][k][l] = t;
      }
  return triple;
}();

// The area-weighted normal moments about the node's center c, d = x - c, a n = a triangle's area
// times its unit normal:  N_i = sum a n_i,  M_ij = sum a n_i mean(d_j),
// Q_ijk = sum a n_i mean(d_j d_k),  C_ijkl = sum a n_i mean(d_j d_k d_l)  (means over each
// triangle, exact for triangles). Q and C are symmetric in all but their first index, so they are
// kept packed, and i is the innermost index (lane 3 a zero pad), so that the updates below are
// loops over 4 lanes that compile to vector arithmetic: n[i] = N_i, m[j][i] = M_ij,
// q[kPair[j][k]][i] = Q_ijk, c[kTriple[j][k][l]][i] = C_ijkl.
struct Moments {
  alignas(32) double n[4] = {};
  alignas(32) double m[3][4] = {};
  alignas(32) double q[6][4] = {};
  alignas(32) double c[10][4] = {};
};

// The 3^D index tuples of degree D and the slot of the monomial each one multiplies (its
// exponents), for SetPolynomial; built at compile time so that its loop unrolls to straight code.
template <int D>
struct Tuples {
  static constexpr int kCount = D == 2 ? 9 : D == 3 ? 27 : 81;
  int index[kCount][D] = {};
  int slot[kCount] = {};
};
template <int D, int K>
constexpr Tuples<D> MakeTuples(const int (&monomials)[K][3]) {
  Tuples<D> tuples;
  for (int t = 0; t < Tuples<D>::kCount; ++t) {
    int exponent[3] = {0, 0, 0};
    for (int d = 0, rest = t; d < D; ++d, rest /= 3) {
      tuples.index[t][d] = rest % 3;
      ++exponent[rest % 3];
    }
    for (int k = 0; k < K; ++k)
      if (monomials[k][0] == exponent[0] && monomials[k][1] == exponent[1] &&
          monomials[k][2] == exponent[2])
        tuples.slot[t] = k;
  }
  return tuples;
}
constexpr Tuples<2> kTuples2 = MakeTuples<2>(kMonomials2);
constexpr Tuples<3> kTuples3 = MakeTuples<3>(kMonomials3);
constexpr Tuples<4> kTuples4 = MakeTuples<4>(kMonomials4);

// coefficients[slot of monomial] = scale * sum of T(i1..iD) over the index tuples with its
// exponents: the polynomial T_{i1..iD} u_i1 .. u_iD in monomials. T need not be symmetric.
template <int D, int K, typename Tensor>
inline void SetPolynomial(const Tuples<D>& tuples, Tensor tensor, double scale,
                          float (&coefficients)[K]) {
  double sum[K] = {};
#pragma GCC unroll 81
  for (int t = 0; t < Tuples<D>::kCount; ++t) sum[tuples.slot[t]] += tensor(tuples.index[t]);
  for (int k = 0; k < K; ++k) coefficients[k] = float(sum[k] * scale);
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
  const double s2 = s * s, s3 = s2 * s, s4 = s3 * s, s5 = s4 * s;
  for (int i = 0; i < 3; ++i) node.p1[i] = float(mo.n[i] * s2);
  if (order < 1) return;
  const double trace = mo.m[0][0] + mo.m[1][1] + mo.m[2][2];
  SetPolynomial(
      kTuples2, [&](const int* i) { return (i[0] == i[1] ? trace : 0.0) - 3.0 * mo.m[i[1]][i[0]]; },
      s3, node.p2);
  if (order < 2) return;
  double v[3] = {};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) v[i] += 2.0 * mo.q[kPair[j][i]][j] + mo.q[kPair[j][j]][i];
  SetPolynomial(
      kTuples3,
      [&](const int* i) {
        return (i[1] == i[2] ? -1.5 * v[i[0]] : 0.0) + 7.5 * mo.q[kPair[i[1]][i[2]]][i[0]];
      },
      s4, node.p3);
  if (order < 3) return;
  double c0 = 0.0, sym[3][3] = {};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      c0 += mo.c[kTriple[i][j][j]][i];
      for (int k = 0; k < 3; ++k)
        sym[j][k] += mo.c[kTriple[i][j][k]][i] + mo.c[kTriple[i][i][k]][j];
    }
  SetPolynomial(
      kTuples4,
      [&](const int* i) {
        const double pairs =
            i[2] == i[3] ? -1.5 * (i[0] == i[1] ? c0 : 0.0) + 7.5 * sym[i[0]][i[1]] : 0.0;
        return pairs - 17.5 * mo.c[kTriple[i[1]][i[2]][i[3]]][i[0]];
      },
      s5, node.p4);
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

// The node center, the middle of the box lo..hi, rounded to float (the traversal's center; the
// radius and the moments are taken about this rounded value). Through volatile: GCC 12 at -O2
// and -O3 was seen to drop the float round trip of the coordinates its SLP vectorizer packed,
// so that the moments and the radius were taken about the unrounded middle.
glm::vec3 RoundedCenter(const glm::dvec3& lo, const glm::dvec3& hi) {
  volatile float rounded[3] = {float(0.5 * (lo.x + hi.x)), float(0.5 * (lo.y + hi.y)),
                               float(0.5 * (lo.z + hi.z))};
  return glm::vec3(rounded[0], rounded[1], rounded[2]);
}

// A kept triangle while the tree is split: its centroid (the split keys) and its index into the
// caller's triangles; moved by each split (no indirection). The centroid is relative to a vertex
// of the mesh and in float: 16 bytes (half the memory the build touches, half the bytes each
// split moves), its rounding (6e-8 of the mesh's size) only deciding between near-equal keys.
struct Item {
  glm::vec3 centroid;
  uint32_t id;
};

// The k-th smallest of the n keys key(0..n-1) (0 <= k < n) into `median`, and how many keys are
// below it into `below`. Floyd-Rivest: two pivots from a regular sample bracket the k-th key, one
// branch-free pass counts the keys below the bracket and copies those inside it (a small part)
// into scratch, and so on in the copy. A bracket that misses or keeps more than half (odd key
// orders, few distinct keys) falls back to std::nth_element on a copy. `keys` and `spare` are
// scratch for n floats.
template <typename Key>
void SelectKth(Key key, size_t n, size_t k, float* keys, float* spare, float& median,
               size_t& below) {
  below = 0;
  const float* source = nullptr;  // null: the keys come from key(i), else from source[i]
  auto at = [&](size_t i) { return source ? source[i] : key(i); };
  float* const buffers[2] = {keys, spare};
  for (int round = 0;; ++round) {
    if (n <= 32) {
      float small[32];
      for (size_t i = 0; i < n; ++i) small[i] = at(i);
      std::nth_element(small, small + k, small + n);
      median = small[k];
      for (size_t i = 0; i < n; ++i) below += small[i] < median;
      return;
    }
    float sample[256];
    const size_t m = n >= 16384 ? 256 : n >= 1024 ? 64 : 16;
    for (size_t j = 0; j < m; ++j) sample[j] = at((2 * j + 1) * n / (2 * m));
    std::sort(sample, sample + m);
    const size_t spread = m >= 256 ? 12 : m >= 64 ? 6 : 3;  // about 3/4 of sqrt(m)
    const size_t r = k * m / n;
    const float low = sample[r > spread ? r - spread : 0];
    const float high = sample[std::min(m - 1, r + spread)];
    float* const inside = buffers[round % 2];  // the other one than source's
    size_t less = 0, count = 0;
    for (size_t i = 0; i < n; ++i) {
      const float v = at(i);
      inside[count] = v;
      less += v < low;
      count += (v >= low) & (v <= high);
    }
    auto slow = [&](float* copy) {  // std::nth_element on a copy of the keys searched
      for (size_t i = 0; i < n; ++i) copy[i] = at(i);
      std::nth_element(copy, copy + k, copy + n);
      median = copy[k];
      for (size_t i = 0; i < n; ++i) below += copy[i] < median;
    };
    if (k < less || k >= less + count) return slow(inside);  // missed (inside is free again)
    below += less;
    k -= less;
    if (low == high) {  // all inside are equal
      median = low;
      return;
    }
    const bool slowly = 2 * count > n;  // few distinct keys: little progress
    n = count;
    source = inside;
    if (slowly) return slow(buffers[(round + 1) % 2]);  // the one not holding `inside`
  }
}

// The centroids' box of a node's triangles.
struct Box {
  glm::vec3 lo{std::numeric_limits<float>::infinity()};
  glm::vec3 hi{-std::numeric_limits<float>::infinity()};
};

// The median split of items[0, n) along `axis` into out[0, n): the first k = n / 2 there are the k
// smallest by centroid[axis], equal keys taken in input order (the order of (key, input index)),
// and both halves keep their input order; `boxes` gets the centroids' boxes of the two halves.
// `keys` and `spare` are scratch for n floats. Comparisons of a median split are coin flips,
// which branches mispredict (std::nth_element spent most of the build on them), so the work here
// is branch-free: small ranges rank each key against all others, large ones find the k-th key
// (SelectKth) and then place each triangle by its key.
constexpr size_t kRankAll = 32;

void MedianSplit(const Item* items, size_t n, int axis, float* keys, float* spare, Item* out,
                 Box (&boxes)[2]) {
  const size_t k = n / 2;
  size_t left = 0, right = k;
  auto place = [&](size_t i, bool goes_left) {
    out[goes_left ? left : right] = items[i];
    left += goes_left;
    right += !goes_left;
  };
  if (n <= kRankAll) {
    float small[kRankAll];
    for (size_t i = 0; i < n; ++i) small[i] = items[i].centroid[axis];
    for (size_t i = 0; i < n; ++i) {
      const float v = small[i];
      size_t rank = 0;
      for (size_t j = 0; j < n; ++j) rank += small[j] < v;
      for (size_t j = 0; j < i; ++j) rank += small[j] == v;
      place(i, rank < k);
    }
  } else {
    float median = 0.0f;
    size_t below = 0;
    SelectKth([&](size_t i) { return items[i].centroid[axis]; }, n, k, keys, spare, median, below);
    // Keys < median first, then k - below of those equal to it, in input order, then the rest.
    const size_t ties = k - below;
    size_t taken = 0;
    for (size_t i = 0; i < n; ++i) {
      const float v = items[i].centroid[axis];
      const bool take = (v == median) & (taken < ties);
      taken += take;
      place(i, (v < median) | take);
    }
  }
  for (int side = 0; side < 2; ++side) {
    Box box;
    for (size_t i = side == 0 ? 0 : k; i < (side == 0 ? k : n); ++i) {
      box.lo = glm::min(box.lo, out[i].centroid);
      box.hi = glm::max(box.hi, out[i].centroid);
    }
    boxes[side] = box;
  }
}

// Adds one triangle's moments about `center` (up to the order needed). With e_v = corner - c,
// s = sum e_v and barycentric means mean(l_a l_b) = (1 + [a=b]) / 12,
// mean(l_a l_b l_c) = (1 + [a=b] + [b=c] + [a=c] + 2 [a=b=c]) / 60:
//   mean(d_j d_k) = (s_j s_k + E_jk) / 12,  E_jk = sum_v e_vj e_vk
//   mean(d_j d_k d_l) = (s_j s_k s_l + E_jk s_l + E_jl s_k + E_kl s_j
//                        + 2 sum_v e_vj e_vk e_vl) / 60
void AddTriangle(const glm::dvec3* corner, const glm::dvec3& an, const glm::dvec3& center,
                 int order, Moments& __restrict mo) {
  const glm::dvec3 e[3] = {corner[0] - center, corner[1] - center, corner[2] - center};
  const glm::dvec3 s = e[0] + e[1] + e[2];
  const glm::dvec3 mean = s / 3.0;
  const double a[4] = {an.x, an.y, an.z, 0.0};
  for (int i = 0; i < 4; ++i) mo.n[i] += a[i];
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 4; ++i) mo.m[j][i] += a[i] * mean[j];
  if (order < 2) return;
  double vertex_pairs[3][6], pairs[6], second[6];
  for (int p = 0; p < 6; ++p) {
    const int j = kPairOf[p][0], k = kPairOf[p][1];
    for (int v = 0; v < 3; ++v) vertex_pairs[v][p] = e[v][j] * e[v][k];
    pairs[p] = vertex_pairs[0][p] + vertex_pairs[1][p] + vertex_pairs[2][p];
    second[p] = (s[j] * s[k] + pairs[p]) * (1.0 / 12.0);
  }
  for (int p = 0; p < 6; ++p)
    for (int i = 0; i < 4; ++i) mo.q[p][i] += a[i] * second[p];
  if (order < 3) return;
  double third[10];
  for (int t = 0; t < 10; ++t) {
    const int j = kTripleOf[t][0], k = kTripleOf[t][1], l = kTripleOf[t][2];
    const int jk = kPair[j][k];
    const double cubes = vertex_pairs[0][jk] * e[0][l] + vertex_pairs[1][jk] * e[1][l] +
                         vertex_pairs[2][jk] * e[2][l];
    third[t] = ((s[j] * s[k] + pairs[jk]) * s[l] + pairs[kPair[j][l]] * s[k] +
                pairs[kPair[k][l]] * s[j] + 2.0 * cubes) *
               (1.0 / 60.0);
  }
  for (int t = 0; t < 10; ++t)
    for (int i = 0; i < 4; ++i) mo.c[t][i] += a[i] * third[t];
}

// parent += child's moments moved from the child's center to the parent's, delta = c_child -
// c_parent (d_parent = d_child + delta, expanded; the parallel-axis rule to third order):
//   M' = M + N delta,  Q'_ijk = Q_ijk + M_ij delta_k + M_ik delta_j + N_i delta_j delta_k,
//   C'_ijkl = C_ijkl + (Q_ijk delta_l + Q_ijl delta_k + Q_ikl delta_j)
//             + (M_ij delta_k delta_l + M_ik delta_j delta_l + M_il delta_j delta_k)
//             + N_i delta_j delta_k delta_l.
// Inner nodes get their moments this way, in O(1) each, instead of from all their triangles.
void AddShifted(const Moments& __restrict ch, const glm::dvec3& delta, int order,
                Moments& __restrict mo) {
  const double e[3] = {delta.x, delta.y, delta.z};
  for (int i = 0; i < 4; ++i) mo.n[i] += ch.n[i];
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 4; ++i) mo.m[j][i] += ch.m[j][i] + ch.n[i] * e[j];
  if (order < 2) return;
  double ee[6];
  for (int p = 0; p < 6; ++p) ee[p] = e[kPairOf[p][0]] * e[kPairOf[p][1]];
  for (int p = 0; p < 6; ++p) {
    const int j = kPairOf[p][0], k = kPairOf[p][1];
    for (int i = 0; i < 4; ++i)
      mo.q[p][i] += ch.q[p][i] + ch.m[j][i] * e[k] + ch.m[k][i] * e[j] + ch.n[i] * ee[p];
  }
  if (order < 3) return;
  for (int t = 0; t < 10; ++t) {
    const int j = kTripleOf[t][0], k = kTripleOf[t][1], l = kTripleOf[t][2];
    const int jk = kPair[j][k], jl = kPair[j][l], kl = kPair[k][l];
    const double eee = ee[jk] * e[l];
    for (int i = 0; i < 4; ++i)
      mo.c[t][i] += ch.c[t][i] + ch.q[jk][i] * e[l] + ch.q[jl][i] * e[k] + ch.q[kl][i] * e[j] +
                    ch.m[j][i] * ee[kl] + ch.m[k][i] * ee[jl] + ch.m[l][i] * ee[jk] + ch.n[i] * eee;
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

void FastWindingNumber::BlockDeleter::operator()(void* block) const { FreeBlock(block, bytes); }

size_t FastWindingNumber::node_count() const { return nodes_count_; }

size_t FastWindingNumber::memory_bytes() const {
  return sizeof(*this) + nodes_count_ * (sizeof(Node) + sizeof(Expansion)) +
         3 * triangles_ * sizeof(glm::dvec3);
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

  // Validation, areas and centroids, in two halves at once when big: each packs its kept
  // triangles at the start of its own range, then the ranges are closed up, so the kept
  // triangles stay in input order (the split below sees the same sequence either way).
  // Scratch: the triangles being split (twice: each split writes the other copy), two arrays of
  // split keys, and per node its r^2 and farthest vertex (for the farthest-vertex search).
  const size_t input = triangles.size();
  const size_t slots = std::max<size_t>(1, input);
  const size_t leaf = options.leaf_triangles;
  // The exact node count of the median splits below, per subtree size (two sizes per depth),
  // so that the arrays are allocated once and a right child's index is known before its left
  // sibling is built (the two halves can then be built at once).
  std::vector<std::pair<size_t, size_t>> subtree_nodes;  // (triangles, nodes), inner sizes
  auto count_nodes = [&](auto&& self, size_t n) -> size_t {
    if (n <= leaf) return 1;
    for (const auto& [size, count] : subtree_nodes)
      if (size == n) return count;
    const size_t count = 1 + self(self, n / 2) + self(self, n - n / 2);
    subtree_nodes.emplace_back(n, count);
    return count;
  };
  const size_t node_bound = count_nodes(count_nodes, slots);  // at least those of the kept
  const size_t items_bytes = Aligned(slots * sizeof(Item), 64);
  const size_t keys_bytes = Aligned(slots * sizeof(float), 64);
  const size_t radii_bytes = Aligned(node_bound * sizeof(double), 64);
  Scratch scratch(2 * items_bytes + 2 * keys_bytes + radii_bytes + node_bound * sizeof(uint32_t));
  char* const scratch_at = static_cast<char*>(scratch.block);
  Item* const items = reinterpret_cast<Item*>(scratch_at);
  Item* const items_split = reinterpret_cast<Item*>(scratch_at + items_bytes);
  float* const keys = reinterpret_cast<float*>(scratch_at + 2 * items_bytes);
  float* const keys_spare = reinterpret_cast<float*>(scratch_at + 2 * items_bytes + keys_bytes);
  double* const radius_squared =  // r^2 unrounded
      reinterpret_cast<double*>(scratch_at + 2 * items_bytes + 2 * keys_bytes);
  uint32_t* const farthest_corner =  // the vertex at r (into corners)
      reinterpret_cast<uint32_t*>(scratch_at + 2 * items_bytes + 2 * keys_bytes + radii_bytes);
  struct Chunk {
    size_t begin = 0, end = 0, kept = 0;
    size_t error_at = std::numeric_limits<size_t>::max();
    bool index_error = false;
  };
  const bool parallel = input >= kParallelTriangles && std::thread::hardware_concurrency() != 1;
  // The centroids' origin: a vertex of the mesh (any will do; an invalid one fails below anyway).
  glm::dvec3 origin(0.0);
  if (input > 0 && triangles[0].x < positions.size())
    origin = glm::dvec3(positions[triangles[0].x]);
  if (!Finite(origin)) origin = glm::dvec3(0.0);
  Chunk chunks[2];
  chunks[0].end = chunks[1].begin = parallel ? input / 2 : input;
  chunks[1].end = input;
  auto scan = [&](Chunk& out) {
    Item* item = items + out.begin;
    for (size_t t = out.begin; t < out.end; ++t) {
      const glm::uvec3& i = triangles[t];
      if (i.x >= positions.size() || i.y >= positions.size() || i.z >= positions.size()) {
        out.error_at = t;
        out.index_error = true;
        break;
      }
      const glm::dvec3 c0(positions[i.x]), c1(positions[i.y]), c2(positions[i.z]);
      if (!Finite(c0) || !Finite(c1) || !Finite(c2)) {
        out.error_at = t;
        break;
      }
      // Exactly degenerate (or underflowing): no solid angle, dropped.
      if (!(glm::length(0.5 * glm::cross(c1 - c0, c2 - c0)) > 0.0)) continue;
      item->centroid = glm::vec3((c0 + c1 + c2) / 3.0 - origin);
      item->id = uint32_t(t);
      ++item;
    }
    out.kept = size_t(item - (items + out.begin));
  };
  RunBoth(
      parallel, [&] { scan(chunks[0]); }, [&] { scan(chunks[1]); });
  size_t kept = 0;
  for (const Chunk& chunk : chunks) {
    if (chunk.error_at != std::numeric_limits<size_t>::max()) {
      const std::string t = std::to_string(chunk.error_at);
      if (chunk.index_error)
        return InvalidArgument("winding: triangle " + t + " indexes past the " +
                               std::to_string(positions.size()) + " positions");
      return InvalidArgument("winding: triangle " + t + " uses a non-finite position");
    }
    if (chunk.begin != kept)
      std::copy(items + chunk.begin, items + chunk.begin + chunk.kept, items + kept);
    kept += chunk.kept;
  }

  auto fwn = std::unique_ptr<FastWindingNumber>(new FastWindingNumber());
  fwn->triangles_ = kept;
  fwn->dropped_ = input - kept;
  if (kept == 0) return fwn;

  const size_t node_total = count_nodes(count_nodes, kept);
  auto nodes_of = [&](size_t n) -> size_t {  // read only: safe from both threads
    if (n <= leaf) return 1;
    for (const auto& [size, count] : subtree_nodes)
      if (size == n) return count;
    std::abort();  // every inner size was counted above
  };
  // One block: nodes, expansions, corners. Every entry is written below (Node and Expansion
  // are aggregates, their storage needs no constructor run).
  const size_t expansions_at = Aligned(node_total * sizeof(Node), 64);
  const size_t corners_at = Aligned(expansions_at + node_total * sizeof(Expansion), 64);
  const size_t block_bytes = corners_at + 3 * kept * sizeof(glm::dvec3);
  fwn->block_ =
      std::unique_ptr<void, BlockDeleter>(AllocateBlock(block_bytes), BlockDeleter{block_bytes});
  char* const block = static_cast<char*>(fwn->block_.get());
  Node* const nodes = reinterpret_cast<Node*>(block);
  Expansion* const expansions = reinterpret_cast<Expansion*>(block + expansions_at);
  glm::dvec3* const corners = reinterpret_cast<glm::dvec3*>(block + corners_at);
  fwn->nodes_count_ = node_total;
  fwn->nodes_ = nodes;
  fwn->expansions_ = expansions;
  fwn->corners_ = corners;

  // The farthest vertex from c among the finished subtrees `a` and `b` (squared distance, the same
  // value a scan of all their vertices gives, and the vertex): depth first, the subtree that may
  // reach farther first, skipping those whose reach |c - c_node| + r_node (with a margin far above
  // rounding) cannot beat the best so far, which starts at the farther of a's and b's own
  // farthest vertices.
  struct Farthest {
    double distance_squared;
    uint32_t corner;
  };
  auto farthest = [&](const glm::dvec3& c, uint32_t a, uint32_t b) {
    auto reach_squared = [&](uint32_t i) {
      const glm::dvec3 d = glm::dvec3(nodes[i].center) - c;
      const double reach = std::sqrt(glm::dot(d, d)) + std::sqrt(radius_squared[i]);
      return reach * reach * (1.0 + 1e-9);
    };
    Farthest best{0.0, 0};
    auto consider = [&](uint32_t corner) {
      const glm::dvec3 d = corners[corner] - c;
      const double distance_squared = glm::dot(d, d);
      if (distance_squared > best.distance_squared) best = {distance_squared, corner};
    };
    consider(farthest_corner[a]);
    consider(farthest_corner[b]);
    struct Pending {
      uint32_t node;
      double reach_squared;
    };
    Pending stack[kStackSize];
    int top = 0;
    auto push_pair = [&](uint32_t x, uint32_t y) {
      Pending px{x, reach_squared(x)}, py{y, reach_squared(y)};
      if (px.reach_squared > py.reach_squared) std::swap(px, py);
      if (px.reach_squared >= best.distance_squared) stack[top++] = px;  // the nearer one waits
      if (py.reach_squared >= best.distance_squared) stack[top++] = py;
    };
    push_pair(a, b);
    while (top > 0) {
      const Pending pending = stack[--top];
      if (pending.reach_squared < best.distance_squared) continue;
      const Node& node = nodes[pending.node];
      if (node.count > 0) {
        const uint32_t first = 3 * node.first;
        for (uint32_t k = first; k < first + 3 * node.count; ++k) consider(k);
      } else {
        push_pair(pending.node + 1, node.first);
      }
    }
    return best;
  };

  // Depth first, left child right after its parent; median splits along the longest axis of
  // the centroids' box keep the depth at log2(triangles / leaf) + 1. Top down the triangles are
  // split, bottom up each node gets its box (the union of its children's), center, radius and
  // moments (its children's, moved to its center). Leaves the node's moments and vertex box in
  // `built`.
  struct Built {
    Moments moments;
    glm::dvec3 lo, hi;
  };
  // `from` holds the node's triangles (`box`: their centroids' box); an inner node splits them
  // into `to`, where its children find them (and split them back).
  auto build = [&](auto&& self, size_t begin, size_t end, uint32_t index, Item* from, Item* to,
                   const Box& box, bool split_threads, Built& built) -> void {
    built.moments = Moments();
    double r2 = 0.0;
    Node node;
    glm::dvec3 center;
    if (end - begin <= leaf) {
      glm::dvec3 vlo(std::numeric_limits<double>::infinity()), vhi(-vlo);
      glm::dvec3* v = corners + 3 * begin;
      for (size_t k = begin; k < end; ++k, v += 3) {
        const glm::uvec3& t = triangles[from[k].id];
        v[0] = glm::dvec3(positions[t.x]);
        v[1] = glm::dvec3(positions[t.y]);
        v[2] = glm::dvec3(positions[t.z]);
        for (int j = 0; j < 3; ++j) {
          vlo = glm::min(vlo, v[j]);
          vhi = glm::max(vhi, v[j]);
        }
      }
      node.center = RoundedCenter(vlo, vhi);
      center = glm::dvec3(node.center);
      v = corners + 3 * begin;
      uint32_t far_corner = uint32_t(3 * begin);
      for (size_t k = 0; k < 3 * (end - begin); ++k) {
        const double distance_squared = glm::dot(v[k] - center, v[k] - center);
        far_corner = distance_squared > r2 ? uint32_t(3 * begin + k) : far_corner;
        r2 = std::max(r2, distance_squared);
      }
      farthest_corner[index] = far_corner;
      for (size_t k = begin; k < end; ++k, v += 3)
        AddTriangle(v, 0.5 * glm::cross(v[1] - v[0], v[2] - v[0]), center, options.order,
                    built.moments);
      node.first = uint32_t(begin);
      node.count = uint32_t(end - begin);
      built.lo = vlo;
      built.hi = vhi;
    } else {
      const glm::vec3 size = box.hi - box.lo;
      const int axis = size.x >= size.y && size.x >= size.z ? 0 : (size.y >= size.z ? 1 : 2);
      const size_t mid = begin + (end - begin) / 2;
      Box boxes[2];
      MedianSplit(from + begin, end - begin, axis, keys + begin, keys_spare + begin, to + begin,
                  boxes);
      const uint32_t left_index = index + 1;
      const uint32_t right_index = uint32_t(left_index + nodes_of(mid - begin));
      Built left, right;
      RunBoth(
          split_threads,
          [&] { self(self, mid, end, right_index, to, from, boxes[1], false, right); },
          [&] { self(self, begin, mid, left_index, to, from, boxes[0], false, left); });
      built.lo = glm::min(left.lo, right.lo);
      built.hi = glm::max(left.hi, right.hi);
      node.center = RoundedCenter(built.lo, built.hi);
      center = glm::dvec3(node.center);
      const Farthest far = farthest(center, left_index, right_index);
      r2 = far.distance_squared;
      farthest_corner[index] = far.corner;
      AddShifted(left.moments, glm::dvec3(nodes[left_index].center) - center, options.order,
                 built.moments);
      AddShifted(right.moments, glm::dvec3(nodes[right_index].center) - center, options.order,
                 built.moments);
      node.first = right_index;
      node.count = 0;
    }
    const double far_squared = options.beta * options.beta * r2;
    node.far_squared = float(far_squared);
    if (double(node.far_squared) < far_squared)
      node.far_squared = std::nextafter(node.far_squared, std::numeric_limits<float>::infinity());
    node.radius = float(std::sqrt(r2));
    if (!(node.radius > 0.0f) || !std::isfinite(node.radius)) node.radius = 1.0f;  // underflow
    expansions[index] = Expansion();  // orders above options.order stay zero
    SetExpansion(built.moments, options.order, node.radius, expansions[index]);
    nodes[index] = node;
    radius_squared[index] = r2;
  };
  Box root;
  for (size_t k = 0; k < kept; ++k) {
    root.lo = glm::min(root.lo, items[k].centroid);
    root.hi = glm::max(root.hi, items[k].centroid);
  }
  Built built;
  build(build, 0, kept, 0, items, items_split, root, parallel, built);
  return fwn;
}

double FastWindingNumber::EvaluateUncounted(const glm::dvec3& p) const {
  if (nodes_count_ == 0) return 0.0;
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
