#include "membrane/membrane.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <type_traits>
#include <utility>

#if defined(__AVX512F__) || defined(__AVX__) || defined(__SSE2__)
#include <immintrin.h>
#endif

#include "error.hpp"

// Layout of the loops: elements are processed in blocks of kBlock. Each block is
// gathered into small SoA rows, the arithmetic runs as plain branch-free loops over
// the block (auto-vectorised), and per-element results are scattered back or
// summed. energies() keeps the plain form (scalar gathers, one pass over triangles
// and one over edges); add_forces, the hot path, has its own layout (two passes
// over the triangles, none over the edges), described at its section below.

namespace lbib::membrane {

namespace {

constexpr int kBlock = 64;

inline size_t sz(int64_t i) { return static_cast<size_t>(i); }

// Strain energy density (per reference area) and its derivatives w1 = ∂w/∂I1,
// w2 = ∂w/∂I2 from tr C and det C.
struct SkalakLaw {
  double ks, kal;
  void dw(double trc, double detc, double& w1, double& w2) const {
    const double I1 = trc - 2.0, I2 = detc - 1.0;
    w1 = ks / 6.0 * (I1 + 1.0);
    w2 = -ks / 6.0 + kal / 6.0 * I2;
  }
  double w(double trc, double detc) const {
    const double I1 = trc - 2.0, I2 = detc - 1.0;
    return ks / 12.0 * (I1 * I1 + 2.0 * I1 - 2.0 * I2) + kal / 12.0 * I2 * I2;
  }
};
struct NeoHookeanLaw {
  double ks;
  void dw(double /*trc*/, double detc, double& w1, double& w2) const {
    w1 = ks / 6.0;
    w2 = -ks / 6.0 / (detc * detc);
  }
  double w(double trc, double detc) const { return ks / 6.0 * (trc + 1.0 / detc - 3.0); }
};

// Positions of the block's triangle corners relative to o: p[3*j + k][i] is
// coordinate k of corner j of triangle t0 + i.
void gather_triangles(const int32_t* tri, int64_t t0, int n, const double* x, const double* o,
                      double (*p)[kBlock]) {
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < 3; ++j) {
      const double* v = x + 3 * sz(tri[3 * (t0 + i) + j]);
      for (int k = 0; k < 3; ++k) p[3 * j + k][i] = v[k] - o[k];
    }
}

template <class Law>
double strain_energy_block(const Law& law, int n, const double* h11, const double* h12,
                           const double* h22, const double* inv_det, const double* area0,
                           const double (*p)[kBlock]) {
  double e = 0.0;
  for (int i = 0; i < n; ++i) {
    const double e1x = p[3][i] - p[0][i], e1y = p[4][i] - p[1][i], e1z = p[5][i] - p[2][i];
    const double e2x = p[6][i] - p[0][i], e2y = p[7][i] - p[1][i], e2z = p[8][i] - p[2][i];
    const double a = e1x * e1x + e1y * e1y + e1z * e1z;
    const double b = e1x * e2x + e1y * e2y + e1z * e2z;
    const double c = e2x * e2x + e2y * e2y + e2z * e2z;
    const double trc = h11[i] * a + 2.0 * h12[i] * b + h22[i] * c;
    const double detc = (a * c - b * b) * inv_det[i];
    e += area0[i] * law.w(trc, detc);
  }
  return e;
}
// Square roots of a block in place, in a loop of their own: GCC does not vectorise
// a loop that calls std::sqrt unless -fno-math-errno (it keeps a branch to set
// errno), so the arithmetic around the roots lives in separate, vectorised loops.
void block_sqrt(double* v, int n) {
  for (int i = 0; i < n; ++i) v[i] = std::sqrt(v[i]);
}
// 6V and 2A of one block (positions relative to the common origin).
void volume_area_block(int n, const double (*p)[kBlock], double& v6, double& a2) {
  alignas(64) double nrm[kBlock];
  double sv = 0.0, sa = 0.0;
  for (int i = 0; i < n; ++i) {
    const double ax = p[0][i], ay = p[1][i], az = p[2][i];
    const double bx = p[3][i], by = p[4][i], bz = p[5][i];
    const double cx = p[6][i], cy = p[7][i], cz = p[8][i];
    sv += ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx);
    const double e1x = bx - ax, e1y = by - ay, e1z = bz - az;
    const double e2x = cx - ax, e2y = cy - ay, e2z = cz - az;
    const double nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
    nrm[i] = nx * nx + ny * ny + nz * nz;
  }
  block_sqrt(nrm, n);
  for (int i = 0; i < n; ++i) sa += nrm[i];
  v6 += sv;
  a2 += sa;
}
// The two outward normals of an edge's triangles (see the header).
inline void hinge_normals(const double* e, const double* u, const double* w, double* N1,
                          double* N2) {
  N1[0] = e[1] * u[2] - e[2] * u[1];
  N1[1] = e[2] * u[0] - e[0] * u[2];
  N1[2] = e[0] * u[1] - e[1] * u[0];
  N2[0] = w[1] * e[2] - w[2] * e[1];
  N2[1] = w[2] * e[0] - w[0] * e[2];
  N2[2] = w[0] * e[1] - w[1] * e[0];
}

// cos θ and sin θ of the signed dihedral angle from the normals, L = |e| and
// R = |N1||N2|: cos θ = N1·N2/R, sin θ = (N1 × N2)·e/(R L).
inline void hinge_angle(const double* e, const double* N1, const double* N2, double L, double R,
                        double& cs, double& sn) {
  cs = (N1[0] * N2[0] + N1[1] * N2[1] + N1[2] * N2[2]) / R;
  const double mx = N1[1] * N2[2] - N1[2] * N2[1];
  const double my = N1[2] * N2[0] - N1[0] * N2[2];
  const double mz = N1[0] * N2[1] - N1[1] * N2[0];
  sn = (mx * e[0] + my * e[1] + mz * e[2]) / (R * L);
}

// Scalar form for the reference and the energy.
inline void dihedral(const double* e, const double* u, const double* w, double& cs, double& sn) {
  double N1[3], N2[3];
  hinge_normals(e, u, w, N1, N2);
  const double n1sq = N1[0] * N1[0] + N1[1] * N1[1] + N1[2] * N1[2];
  const double n2sq = N2[0] * N2[0] + N2[1] * N2[1] + N2[2] * N2[2];
  hinge_angle(e, N1, N2, std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]), std::sqrt(n1sq * n2sq),
              cs, sn);
}

// ------------------------------------------------------------------ add_forces
//
// Two passes over the triangles, in blocks of kBlock, and none over the edges;
// nothing is allocated once the per-thread scratch has grown to the mesh:
//   1. prep (only with κB, κV or κA): gather the corners; per triangle q = 1/|N| and
//      the unit normal n̂ into the scratch, and the 8-lane partial sums of 6V and 2A,
//      after which cv and ca are known;
//   2. forces: gather the corners again (cheaper than caching them); the bending
//      coefficients of the block's hinges (bend_block), then the corner forces of
//      every term in one loop (TriBlock), scattered once into a 4-per-vertex
//      accumulator; F += accumulator at the end.
// Bending without an edge pass. The bending force of an edge points along the
// normals of its two triangles; the part along N_t needs only t's own corners and
// s = κB sin(θ − θ0), and s needs the neighbour's unit normal n̂'. So each triangle
// evaluates the hinge of each of its three edges (every hinge twice, once from
// each side, the same s to round-off: both sides read the same n̂ bits from the
// prep) and applies its own half. With the triangle's traversal F → T of the edge,
// opposite corner O, E = x_T − x_F, L = |E| and the corner dots
// δ_F = (x_T − x_F)·(x_O − x_F), δ_T = (x_F − x_T)·(x_O − x_T) (δ_F + δ_T = L²),
//   cos θ = n̂·n̂',  sin θ = (n̂ × n̂')·E/L,  s = κB (sin θ cos θ0 − cos θ sin θ0),
//   f_F += −(s/L) δ_T N/|N|²,  f_T += −(s/L) δ_F N/|N|²,  f_O += (s/L) L² N/|N|²,
// which is −s ∂θ/∂x restricted to this triangle's normal, whichever of T1, T2 of the
// header the triangle is (∂θ/∂x_c = −L N1/|N1|², ∂θ/∂x_d = −L N2/|N2|²,
// ∂θ/∂x_a = −[(u·e − L²) N1/(L|N1|²) + (w·e − L²) N2/(L|N2|²)],
// ∂θ/∂x_b = (u·e) N1/(L|N1|²) + (w·e) N2/(L|N2|²): Bridson et al. 2003 in this
// file's orientation; in the T1 frame u·e = δ_F, L² − u·e = δ_T). Compared with a
// pass over the edges this drops the gather of 4 vertices and the scatter of 12
// coordinates per edge for a gather of the 3 neighbours' n̂ per triangle.
//
// Vectorisation (GCC 12, -O3 -march=native, checked with -fopt-info-vec): every
// arithmetic loop over a block (prep_normsq, prep_block, edge_lengths_sq,
// bend_block, TriBlock, accumulate) is branch-free on SoA rows with __restrict
// pointers and is vectorised with 64-byte vectors. Square roots get a step of
// their own (sqrt_row, intrinsics): GCC does not vectorise std::sqrt without
// -fno-math-errno, a scalar root costs ~8× a vector one on the test machine, and
// the intrinsics return the same correctly rounded roots. The moves (gathers and
// scatters) are explicit AVX-512 code, see below. V and A are summed in fixed
// 8-lane partial sums and every accumulation runs in a fixed order: each call gives
// the same bits, whatever the thread (each has its own scratch).

constexpr int kLanes = 8;
static_assert(kBlock % kLanes == 0, "blocks hold whole lanes");

// Square roots of v[0, n) in place; v is 64-byte aligned.
inline void sqrt_row(double* v, int n) {
  int i = 0;
#if defined(__AVX512F__)
  // the zero-masked form: GCC 12's _mm512_sqrt_pd trips -Wmaybe-uninitialized
  for (; i + 8 <= n; i += 8)
    _mm512_store_pd(v + i,
                    _mm512_maskz_sqrt_pd(static_cast<__mmask8>(0xff), _mm512_load_pd(v + i)));
#elif defined(__AVX__)
  for (; i + 4 <= n; i += 4) _mm256_store_pd(v + i, _mm256_sqrt_pd(_mm256_load_pd(v + i)));
#elif defined(__SSE2__)
  for (; i + 2 <= n; i += 2) _mm_store_pd(v + i, _mm_sqrt_pd(_mm_load_pd(v + i)));
#endif
  for (; i < n; ++i) v[i] = std::sqrt(v[i]);
}

// acc[l] += Σ v[i] over i ≡ l (mod kLanes); v is padded with zeros to whole lanes.
inline void accumulate(double* __restrict acc, double* __restrict v, int n) {
  const int m = (n + kLanes - 1) / kLanes * kLanes;
  for (int i = n; i < m; ++i) v[i] = 0.0;
  for (int i0 = 0; i0 < m; i0 += kLanes)
    for (int l = 0; l < kLanes; ++l) acc[l] += v[i0 + l];
}
inline double lane_sum(const double* acc) {
  double s = 0.0;
  for (int l = 0; l < kLanes; ++l) s += acc[l];
  return s;
}

// ---- gathers and scatters of xyz triples
//
// As scalar code these moves were add_forces' largest cost; in the form below they
// are not: a layout without any transposes (8 meshes of one cell type, one per
// vector lane, session 11) was only 7–9 % faster warm and slower in the suspension
// (docs/performance.md), so the arithmetic bounds the kernel. With AVX-512 (F
// and VL) a group of 8 triangles loads each corner's (x, y, z) as one 256-bit load
// with the fourth lane masked off (no read past the array) and transposes them in
// registers into the SoA rows (vpermt2pd); the scatter transposes back and adds
// into a per-thread accumulator of 4 doubles per vertex with plain aligned 256-bit
// read-add-writes, so that a vertex updated again by the next triangles is
// forwarded from the store buffer. On the AMD Zen 5 test machine scalar loads and
// read-add-writes were 2.3× and 1.6× slower than these, GCC's own vectorisation
// of the gather (vgatherdpd) 2.7× slower, and a masked 3-wide store into F, which
// is not forwarded, 2× slower than scalar. The rest of a block (fewer than 8
// triangles), and every block without AVX-512, takes the scalar loops. Either path
// adds into each vertex in a fixed order; the two orders differ (round-off only).

#if defined(__AVX512F__) && defined(__AVX512VL__)
// rows[0..2][0..8) = (x, y, z) of the 8 points base + stride·idx[l·is], l = 0..7
inline void gather8(const double* base, int64_t stride, const int32_t* idx, int is, double* rx,
                    double* ry, double* rz) {
  const __mmask8 m = 0x7;
  auto ld = [&](int l) { return _mm256_maskz_loadu_pd(m, base + stride * idx[l * is]); };
  // (zero-masked insert/extract: GCC 12's plain forms trip -Wmaybe-uninitialized)
  auto pair = [&](int l) {
    return _mm512_maskz_insertf64x4(0xff, _mm512_castpd256_pd512(ld(l)), ld(l + 1), 1);
  };
  const __m512d a0 = pair(0), a1 = pair(2), a2 = pair(4), a3 = pair(6);
  // a0 = x0 y0 z0 · x1 y1 z1 ·; b0 = x0 x1 x2 x3 y0 y1 y2 y3, b1 = z0 z1 z2 z3 · · · ·
  const __m512i ixy = _mm512_set_epi64(13, 9, 5, 1, 12, 8, 4, 0);
  const __m512i iz = _mm512_set_epi64(15, 11, 7, 3, 14, 10, 6, 2);
  const __m512d b0 = _mm512_permutex2var_pd(a0, ixy, a1), b1 = _mm512_permutex2var_pd(a0, iz, a1);
  const __m512d b2 = _mm512_permutex2var_pd(a2, ixy, a3), b3 = _mm512_permutex2var_pd(a2, iz, a3);
  const __m512i lo = _mm512_set_epi64(11, 10, 9, 8, 3, 2, 1, 0);
  const __m512i hi = _mm512_set_epi64(15, 14, 13, 12, 7, 6, 5, 4);
  _mm512_store_pd(rx, _mm512_permutex2var_pd(b0, lo, b2));
  _mm512_store_pd(ry, _mm512_permutex2var_pd(b0, hi, b2));
  _mm512_store_pd(rz, _mm512_permutex2var_pd(b1, lo, b3));
}

// The 8 points of rows (x, y, z) as 4 registers of two (x, y, z, z) quadruples.
inline void interleave8(const double* rx, const double* ry, const double* rz, __m512d* d) {
  const __m512d x = _mm512_load_pd(rx), y = _mm512_load_pd(ry), z = _mm512_load_pd(rz);
  const __m512d c0 = _mm512_permutex2var_pd(x, _mm512_set_epi64(11, 3, 10, 2, 9, 1, 8, 0), y);
  const __m512d c1 = _mm512_permutex2var_pd(x, _mm512_set_epi64(15, 7, 14, 6, 13, 5, 12, 4), y);
  d[0] = _mm512_permutex2var_pd(c0, _mm512_set_epi64(9, 9, 3, 2, 8, 8, 1, 0), z);
  d[1] = _mm512_permutex2var_pd(c0, _mm512_set_epi64(11, 11, 7, 6, 10, 10, 5, 4), z);
  d[2] = _mm512_permutex2var_pd(c1, _mm512_set_epi64(13, 13, 3, 2, 12, 12, 1, 0), z);
  d[3] = _mm512_permutex2var_pd(c1, _mm512_set_epi64(15, 15, 7, 6, 14, 14, 5, 4), z);
}

// acc4[4 idx[l·is] + k] += row_k[l] (k < 3; lane 3 of acc4 collects junk)
inline void scatter8(double* acc4, const int32_t* idx, int is, const double* rx, const double* ry,
                     const double* rz) {
  __m512d d[4];
  interleave8(rx, ry, rz, d);
  for (int h = 0; h < 4; ++h) {
    double* a = acc4 + 4 * static_cast<int64_t>(idx[2 * h * is]);
    double* b = acc4 + 4 * static_cast<int64_t>(idx[(2 * h + 1) * is]);
    _mm256_store_pd(a,
                    _mm256_add_pd(_mm256_load_pd(a), _mm512_maskz_extractf64x4_pd(0xf, d[h], 0)));
    _mm256_store_pd(b,
                    _mm256_add_pd(_mm256_load_pd(b), _mm512_maskz_extractf64x4_pd(0xf, d[h], 1)));
  }
}

// out4[4 (t0 + l) + k] = row_k[l] for l = 0..7 (k < 3; lane 3 junk)
inline void store8(double* out4, const double* rx, const double* ry, const double* rz) {
  __m512d d[4];
  interleave8(rx, ry, rz, d);
  for (int h = 0; h < 4; ++h) _mm512_store_pd(out4 + 8 * h, d[h]);
}
#endif

// Corners of the block's triangles: p[3 j + k][i] = x_k of corner j of t0 + i.
void gather_corners(const int32_t* tri, int64_t t0, int n, const double* x,
                    double (*__restrict p)[kBlock]) {
  int i = 0;
#if defined(__AVX512F__) && defined(__AVX512VL__)
  for (; i + 8 <= n; i += 8)
    for (int j = 0; j < 3; ++j)
      gather8(x, 3, tri + 3 * (t0 + i) + j, 3, &p[3 * j][i], &p[3 * j + 1][i], &p[3 * j + 2][i]);
#endif
  for (; i < n; ++i)
    for (int j = 0; j < 3; ++j) {
      const double* v = x + 3 * sz(tri[3 * (t0 + i) + j]);
      for (int k = 0; k < 3; ++k) p[3 * j + k][i] = v[k];
    }
}

// acc4[4 v + k] += f[3 j + k][i] for corner j = v of the block's triangles.
void scatter_corners(const int32_t* tri, int64_t t0, int n, const double (*__restrict f)[kBlock],
                     double* __restrict acc4) {
  int i = 0;
#if defined(__AVX512F__) && defined(__AVX512VL__)
  for (; i + 8 <= n; i += 8)
    for (int j = 0; j < 3; ++j)
      scatter8(acc4, tri + 3 * (t0 + i) + j, 3, &f[3 * j][i], &f[3 * j + 1][i], &f[3 * j + 2][i]);
#endif
  for (; i < n; ++i)
    for (int j = 0; j < 3; ++j) {
      double* v = acc4 + 4 * sz(tri[3 * (t0 + i) + j]);
      for (int k = 0; k < 3; ++k) v[k] += f[3 * j + k][i];
    }
}

// Unit normals of the neighbours across the three local edges (nh4: 4 per triangle):
// nb[3 k + c][i] = n̂_c of the triangle across local edge k of t0 + i.
void gather_neighbour_normals(const int32_t* nbr, int64_t nt, int64_t t0, int n, const double* nh4,
                              double (*__restrict nb)[kBlock]) {
  for (int k = 0; k < 3; ++k) {
    const int32_t* idx = nbr + sz(k * nt + t0);
    int i = 0;
#if defined(__AVX512F__) && defined(__AVX512VL__)
    for (; i + 8 <= n; i += 8)
      gather8(nh4, 4, idx + i, 1, &nb[3 * k][i], &nb[3 * k + 1][i], &nb[3 * k + 2][i]);
#endif
    for (; i < n; ++i)
      for (int c = 0; c < 3; ++c) nb[3 * k + c][i] = nh4[4 * sz(idx[i]) + sz(c)];
  }
}

// nh4[4 (t0 + i) + c] = nh[c][i] (block rows to 4 per triangle).
void store_normals(int n, const double (*__restrict nh)[kBlock], double* __restrict nh4) {
  int i = 0;
#if defined(__AVX512F__) && defined(__AVX512VL__)
  for (; i + 8 <= n; i += 8) store8(nh4 + 4 * i, &nh[0][i], &nh[1][i], &nh[2][i]);
#endif
  for (; i < n; ++i)
    for (int c = 0; c < 3; ++c) nh4[4 * i + c] = nh[c][i];
}

// Prep of one block: |N|² first (nsq, rooted after), then q = 1/|N|, n̂ = N q,
// vol[i] = 6 V_t = r0·(r1 × r2) with r = p − o, and area[i] = |N| = 2 A_t.
void prep_normsq(int n, const double (*__restrict p)[kBlock], double* __restrict nsq) {
  for (int i = 0; i < n; ++i) {
    const double e1x = p[3][i] - p[0][i], e1y = p[4][i] - p[1][i], e1z = p[5][i] - p[2][i];
    const double e2x = p[6][i] - p[0][i], e2y = p[7][i] - p[1][i], e2z = p[8][i] - p[2][i];
    const double nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
    nsq[i] = nx * nx + ny * ny + nz * nz;
  }
}
void prep_block(int n, const double (*__restrict p)[kBlock], const double* __restrict o,
                const double* __restrict nrm, double* __restrict q, double (*__restrict nh)[kBlock],
                double* __restrict vol, double* __restrict area) {
  const double ox = o[0], oy = o[1], oz = o[2];
  for (int i = 0; i < n; ++i) {
    const double ax = p[0][i] - ox, ay = p[1][i] - oy, az = p[2][i] - oz;
    const double bx = p[3][i] - ox, by = p[4][i] - oy, bz = p[5][i] - oz;
    const double cx = p[6][i] - ox, cy = p[7][i] - oy, cz = p[8][i] - oz;
    vol[i] = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx);
    const double e1x = p[3][i] - p[0][i], e1y = p[4][i] - p[1][i], e1z = p[5][i] - p[2][i];
    const double e2x = p[6][i] - p[0][i], e2y = p[7][i] - p[1][i], e2z = p[8][i] - p[2][i];
    const double nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
    const double r = 1.0 / nrm[i];
    q[i] = r;
    nh[0][i] = nx * r;
    nh[1][i] = ny * r;
    nh[2][i] = nz * r;
    area[i] = nrm[i];
  }
}

// |E_k|² of the three local edges of each triangle of a block (rooted after):
// E_0 = p1 − p0, E_1 = p2 − p1, E_2 = p0 − p2.
void edge_lengths_sq(int n, const double (*__restrict p)[kBlock], double (*__restrict l)[kBlock]) {
  for (int i = 0; i < n; ++i) {
    const double e1x = p[3][i] - p[0][i], e1y = p[4][i] - p[1][i], e1z = p[5][i] - p[2][i];
    const double e2x = p[6][i] - p[0][i], e2y = p[7][i] - p[1][i], e2z = p[8][i] - p[2][i];
    const double dx = e2x - e1x, dy = e2y - e1y, dz = e2z - e1z;
    l[0][i] = e1x * e1x + e1y * e1y + e1z * e1z;
    l[1][i] = dx * dx + dy * dy + dz * dz;
    l[2][i] = e2x * e2x + e2y * e2y + e2z * e2z;
  }
}

struct NoLaw {};  // strain off

// Bending coefficients of one block (see above): β_j q², the factor of N in the
// bending force of corner j, for the hinges of the three local edges (F = corner
// k, T = k + 1, O = k + 2) from n̂ of the prep (the same bits the neighbour
// sees), the neighbours' n̂ (nb), L_k (len) and the reference angles c0, s0 (rows
// of stride cs0). A loop of its own: fused into TriBlock, the body ran out of the
// 32 vector registers (35 stack accesses per iteration; 5 when split), at no
// measurable gain either way on the test machine.
void bend_block(int n, double kb, const double (*__restrict p)[kBlock], const double* __restrict nh,
                int64_t ns, const double* __restrict q, const double (*__restrict nb)[kBlock],
                const double (*__restrict len)[kBlock], const double* __restrict c0,
                const double* __restrict s0, int64_t cs0, double (*__restrict beta)[kBlock]) {
  for (int i = 0; i < n; ++i) {
    const double e1x = p[3][i] - p[0][i], e1y = p[4][i] - p[1][i], e1z = p[5][i] - p[2][i];
    const double e2x = p[6][i] - p[0][i], e2y = p[7][i] - p[1][i], e2z = p[8][i] - p[2][i];
    const double dx = p[6][i] - p[3][i], dy = p[7][i] - p[4][i], dz = p[8][i] - p[5][i];
    const double ux = nh[i], uy = nh[ns + i], uz = nh[2 * ns + i];
    // corner dots δ0 = e1·e2, δ1 = −e1·d_0, δ2 = e2·d_0 (d_0 = p2 − p1)
    const double d0 = e1x * e2x + e1y * e2y + e1z * e2z;
    const double d1 = -(e1x * dx + e1y * dy + e1z * dz);
    const double d2 = e2x * dx + e2y * dy + e2z * dz;
    const double L0 = len[0][i], L1 = len[1][i], L2 = len[2][i];
    const double inv = 1.0 / (L0 * L1 * L2);
    const double il0 = inv * (L1 * L2), il1 = inv * (L0 * L2), il2 = inv * (L0 * L1);
    // ρ_k = s_k / L_k, s_k = κB (sin θ cos θ0 − cos θ sin θ0), E_k = e1, d_0, −e2
    auto rho = [&](int k, double ex, double ey, double ez, double il) {
      const double mx = nb[3 * k][i], my = nb[3 * k + 1][i], mz = nb[3 * k + 2][i];
      const double cs = ux * mx + uy * my + uz * mz;
      const double cx = uy * mz - uz * my, cy = uz * mx - ux * mz, cz = ux * my - uy * mx;
      const double sn = (cx * ex + cy * ey + cz * ez) * il;
      return kb * (sn * c0[k * cs0 + i] - cs * s0[k * cs0 + i]) * il;
    };
    const double r0 = rho(0, e1x, e1y, e1z, il0);
    const double r1 = rho(1, dx, dy, dz, il1);
    const double r2 = rho(2, -e2x, -e2y, -e2z, il2);
    // edge k: F = k gets −ρ δ_{k+1}, T = k + 1 gets −ρ δ_k, O = k + 2 gets ρ L²
    const double q2 = q[i] * q[i];
    beta[0][i] = (r1 * (L1 * L1) - r0 * d1 - r2 * d2) * q2;
    beta[1][i] = (r2 * (L2 * L2) - r1 * d2 - r0 * d0) * q2;
    beta[2][i] = (r0 * (L0 * L0) - r2 * d0 - r1 * d1) * q2;
  }
}

// Corner forces of one block of triangles, f[3 j + k][i] = −∂E/∂x_k of corner j
// (per-triangle arrays already offset to the block). With
// e1 = p1 − p0, e2 = p2 − p0, N = e1 × e2 and d_j = p_{j+2} − p_{j+1}:
//   strain: g1 = ∂E/∂e1, g2 = ∂E/∂e2; with a, b, c = e1·e1, e1·e2, e2·e2,
//     ∂trC/∂e1 = 2(H11 e1 + H12 e2), ∂trC/∂e2 = 2(H12 e1 + H22 e2),
//     ∂detC/∂e1 = 2(c e1 − b e2)/detG0, ∂detC/∂e2 = 2(a e2 − b e1)/detG0,
//     so g1 = α11 e1 + α12 e2, g2 = α12 e1 + α22 e2; f0 = g1 + g2, f1 = −g1, f2 = −g2;
//   volume (cv = −κV (V − V0)/V0 / 6): f_j += cv r_{j+1} × r_{j+2} (r = p − o)
//     = cv (c × d_j + N/3), c the centroid − o (exact: r'_{j+1} × r'_{j+2} = N/3
//     for positions r' relative to the centroid);
//   area (ca = −κA (A − A0)/A0 / 2): f_j += ca n̂ × d_j;
//     so volume and area share one set of cross products, (cv c + ca q N) × d_j;
//   bending (see above): hinge of local edge k (F = corner k, T = k + 1, O = k + 2)
//     from n̂ of the prep (the same bits the neighbour sees), nb the neighbours' n̂,
//     len[k] = L_k and the edge's reference angle c0, s0: f_j += β_j q² N;
//     volume's N/3 joins it.
template <class Law, bool kVol, bool kArea, bool kBend>
struct TriBlock {
  static void run(const Law& law, int n, const double* __restrict h11, const double* __restrict h12,
                  const double* __restrict h22, const double* __restrict inv_det,
                  const double* __restrict area0, const double (*__restrict p)[kBlock],
                  const double* __restrict o, double cv, double ca, const double* __restrict q,
                  const double (*__restrict beta)[kBlock], double (*__restrict f)[kBlock]) {
    constexpr bool kStrain = !std::is_same<Law, NoLaw>::value;
    const double third = 1.0 / 3.0;
    for (int i = 0; i < n; ++i) {
      const double p0x = p[0][i], p0y = p[1][i], p0z = p[2][i];
      const double p1x = p[3][i], p1y = p[4][i], p1z = p[5][i];
      const double p2x = p[6][i], p2y = p[7][i], p2z = p[8][i];
      const double e1x = p1x - p0x, e1y = p1y - p0y, e1z = p1z - p0z;
      const double e2x = p2x - p0x, e2y = p2y - p0y, e2z = p2z - p0z;
      double f0x = 0, f0y = 0, f0z = 0, f1x = 0, f1y = 0, f1z = 0, f2x = 0, f2y = 0, f2z = 0;
      if constexpr (kStrain) {
        const double a = e1x * e1x + e1y * e1y + e1z * e1z;
        const double b = e1x * e2x + e1y * e2y + e1z * e2z;
        const double c = e2x * e2x + e2y * e2y + e2z * e2z;
        const double trc = h11[i] * a + 2.0 * h12[i] * b + h22[i] * c;
        const double detc = (a * c - b * b) * inv_det[i];
        double w1, w2;
        law.dw(trc, detc, w1, w2);
        const double s = 2.0 * area0[i];
        const double qq = w2 * inv_det[i];
        const double a11 = s * (w1 * h11[i] + qq * c);
        const double a12 = s * (w1 * h12[i] - qq * b);
        const double a22 = s * (w1 * h22[i] + qq * a);
        const double g1x = a11 * e1x + a12 * e2x, g1y = a11 * e1y + a12 * e2y,
                     g1z = a11 * e1z + a12 * e2z;
        const double g2x = a12 * e1x + a22 * e2x, g2y = a12 * e1y + a22 * e2y,
                     g2z = a12 * e1z + a22 * e2z;
        f0x = g1x + g2x;
        f0y = g1y + g2y;
        f0z = g1z + g2z;
        f1x = -g1x;
        f1y = -g1y;
        f1z = -g1z;
        f2x = -g2x;
        f2y = -g2y;
        f2z = -g2z;
      }
      if constexpr (kVol || kArea || kBend) {
        const double nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z,
                     nz = e1x * e2y - e1y * e2x;
        const double dx = p2x - p1x, dy = p2y - p1y, dz = p2z - p1z;  // d_0; d_1 = −e2, d_2 = e1
        if constexpr (kVol || kArea) {
          double wx = 0, wy = 0, wz = 0;
          if constexpr (kVol) {
            wx = cv * ((p0x + p1x + p2x) * third - o[0]);
            wy = cv * ((p0y + p1y + p2y) * third - o[1]);
            wz = cv * ((p0z + p1z + p2z) * third - o[2]);
          }
          if constexpr (kArea) {
            const double s = ca * q[i];
            wx += s * nx;
            wy += s * ny;
            wz += s * nz;
          }
          f0x += wy * dz - wz * dy;
          f0y += wz * dx - wx * dz;
          f0z += wx * dy - wy * dx;
          f1x += wz * e2y - wy * e2z;
          f1y += wx * e2z - wz * e2x;
          f1z += wy * e2x - wx * e2y;
          f2x += wy * e1z - wz * e1y;
          f2y += wz * e1x - wx * e1z;
          f2z += wx * e1y - wy * e1x;
        }
        if constexpr (kVol || kBend) {
          double b0 = 0, b1 = 0, b2 = 0;
          if constexpr (kBend) {
            b0 = beta[0][i];
            b1 = beta[1][i];
            b2 = beta[2][i];
          }
          if constexpr (kVol) {
            const double v = cv * third;
            b0 += v;
            b1 += v;
            b2 += v;
          }
          f0x += b0 * nx;
          f0y += b0 * ny;
          f0z += b0 * nz;
          f1x += b1 * nx;
          f1y += b1 * ny;
          f1z += b1 * nz;
          f2x += b2 * nx;
          f2y += b2 * ny;
          f2z += b2 * nz;
        }
      }
      f[0][i] = f0x;
      f[1][i] = f0y;
      f[2][i] = f0z;
      f[3][i] = f1x;
      f[4][i] = f1y;
      f[5][i] = f1z;
      f[6][i] = f2x;
      f[7][i] = f2y;
      f[8][i] = f2z;
    }
  }
};

// F[3 v + k] += acc4[4 v + k] (k < 3).
void add_accumulator(int64_t nv, const double* __restrict acc4, double* __restrict F) {
  for (int64_t v = 0; v < nv; ++v)
    for (int k = 0; k < 3; ++k) F[3 * v + k] += acc4[4 * v + k];
}

// Per-thread scratch of add_forces, grown on demand and kept (add_forces runs
// concurrently for different meshes from OpenMP threads, each with its own):
// n̂ rows and q = 1/|N| (SoA, ntris each), n̂ again as 4 per triangle (the
// neighbours' gather), and the accumulator of 4 per vertex. 64-byte aligned.
struct Scratch {
  std::vector<double> buf;
  double *nh, *q, *nh4, *acc4;
  void reserve(int64_t nt, int64_t nv) {
    const size_t n4 = (sz(4 * nt) + 7) / 8 * 8;  // nh4 and acc4 start on 64 bytes
    const size_t need = n4 + n4 + sz(4 * nv) + 8;
    if (buf.size() < need) buf.assign(need, 0.0);
    const auto addr = reinterpret_cast<uintptr_t>(buf.data());
    double* base = buf.data() + ((64 - addr % 64) % 64) / sizeof(double);
    nh = base;
    q = nh + 3 * nt;
    nh4 = base + n4;
    acc4 = nh4 + n4;
  }
};
Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

struct ForcePass {
  const int32_t* tri;
  const int32_t* nbr;
  int64_t nt;
  const double* x;
  const double* o;
  const double *h11, *h12, *h22, *inv_det, *area0, *cos0t, *sin0t;
  double cv, ca, kb;
  const double *nh, *q, *nh4;  // from the prep (filled only with κB, κV or κA)
  double* acc4;
};

template <class Law, bool kVol, bool kArea, bool kBend>
void force_pass(const Law& law, const ForcePass& fp) {
  alignas(64) double p[9][kBlock];
  alignas(64) double nb[9][kBlock];
  alignas(64) double len[3][kBlock];
  alignas(64) double beta[3][kBlock];
  alignas(64) double f[9][kBlock];
  const int64_t nt = fp.nt;
  for (int64_t t0 = 0; t0 < nt; t0 += kBlock) {
    const int n = static_cast<int>(std::min<int64_t>(kBlock, nt - t0));
    const size_t s = sz(t0);
    gather_corners(fp.tri, t0, n, fp.x, p);
    if constexpr (kBend) {
      gather_neighbour_normals(fp.nbr, nt, t0, n, fp.nh4, nb);
      edge_lengths_sq(n, p, len);
      for (auto& row : len) sqrt_row(row, n);
    }
    const double* q = kArea || kBend ? fp.q + s : nullptr;
    if constexpr (kBend)
      bend_block(n, fp.kb, p, fp.nh + s, nt, q, nb, len, fp.cos0t + s, fp.sin0t + s, nt, beta);
    TriBlock<Law, kVol, kArea, kBend>::run(law, n, fp.h11 + s, fp.h12 + s, fp.h22 + s,
                                           fp.inv_det + s, fp.area0 + s, p, fp.o, fp.cv, fp.ca, q,
                                           beta, f);
    scatter_corners(fp.tri, t0, n, f, fp.acc4);
  }
}

// The 8 combinations of volume, area and bending for one law.
template <class Law>
void force_pass_any(const Law& law, const ForcePass& fp, bool vol, bool area, bool bend) {
  using Pass = void (*)(const Law&, const ForcePass&);
  static constexpr Pass pass[8] = {
      force_pass<Law, false, false, false>, force_pass<Law, false, false, true>,
      force_pass<Law, false, true, false>,  force_pass<Law, false, true, true>,
      force_pass<Law, true, false, false>,  force_pass<Law, true, false, true>,
      force_pass<Law, true, true, false>,   force_pass<Law, true, true, true>};
  pass[(vol ? 4 : 0) + (area ? 2 : 0) + (bend ? 1 : 0)](law, fp);
}

struct HalfEdge {
  uint64_t key;
  int32_t t;
  int8_t k;  // local index of the edge's first vertex in t
};

}  // namespace

Membrane::Membrane(const TriMesh& reference) {
  auto sh = std::make_shared<Shape>();
  Shape& S = *sh;
  S.ref = reference;
  TriMesh& ref = S.ref;
  if (ref.x.size() % 3 != 0 || ref.tri.size() % 3 != 0)
    fail(LBIB_EINVAL, "Membrane: the arrays hold ", ref.x.size(), " coordinates and ",
         ref.tri.size(), " indices, not multiples of 3");
  const int64_t nv = ref.nverts(), nt = ref.ntris();
  const int32_t* tri = ref.tri.data();
  for (int64_t i = 0; i < 3 * nt; ++i)
    if (tri[i] < 0 || tri[i] >= nv)
      fail(LBIB_EINVAL, "Membrane: triangle ", i / 3, " references vertex ", tri[i],
           ", but the mesh has ", nv, " vertices");
  std::vector<HalfEdge> he(sz(3 * nt));
  for (int64_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) {
      const int32_t a = tri[3 * t + k], b = tri[3 * t + (k + 1) % 3];
      const uint64_t key =
          (static_cast<uint64_t>(std::min(a, b)) << 32) | static_cast<uint64_t>(std::max(a, b));
      he[sz(3 * t + k)] = {key, static_cast<int32_t>(t), static_cast<int8_t>(k)};
    }
  std::sort(he.begin(), he.end(), [](const HalfEdge& p, const HalfEdge& q) {
    return p.key < q.key || (p.key == q.key && p.t < q.t);
  });
  std::vector<int32_t>& ea = S.ea, &eb = S.eb, &ec = S.ec, &ed = S.ed, &tedge = S.tedge,
                      &tnbr = S.tnbr;
  const size_t ne = he.size() / 2;
  ea.reserve(ne);
  eb.reserve(ne);
  ec.reserve(ne);
  ed.reserve(ne);
  tedge.resize(sz(3 * nt));
  tnbr.resize(sz(3 * nt));
  for (size_t i = 0; i < he.size(); i += 2) {
    const auto lo = static_cast<int32_t>(he[i].key >> 32);
    const auto hi = static_cast<int32_t>(he[i].key & 0xffffffffu);
    if (i + 1 >= he.size() || he[i + 1].key != he[i].key ||
        (i + 2 < he.size() && he[i + 2].key == he[i].key))
      fail(LBIB_EINVAL, "Membrane: edge (", lo, ", ", hi,
           ") is not shared by exactly two triangles (validate the surface first)");
    const int32_t* t1 = tri + 3 * he[i].t;
    const int32_t* t2 = tri + 3 * he[i + 1].t;
    const int k1 = he[i].k, k2 = he[i + 1].k;
    if (t1[k1] == t2[k2])
      fail(LBIB_EINVAL, "Membrane: triangles ", he[i].t, " and ", he[i + 1].t, " traverse edge (",
           lo, ", ", hi, ") in the same direction (validate the surface first)");
    ea.push_back(t1[k1]);
    eb.push_back(t1[(k1 + 1) % 3]);
    ec.push_back(t1[(k1 + 2) % 3]);
    ed.push_back(t2[(k2 + 2) % 3]);
    const auto e = static_cast<int32_t>(ea.size() - 1);
    tedge[sz(k1 * nt + he[i].t)] = e;
    tedge[sz(k2 * nt + he[i + 1].t)] = e;
    tnbr[sz(k1 * nt + he[i].t)] = he[i + 1].t;
    tnbr[sz(k2 * nt + he[i + 1].t)] = he[i].t;
  }
  S.r = compute_reference(S, ref.x.data());
  S.fingerprint = fingerprint(ref.tri, ref.x);
  shape_ = std::move(sh);
}

Membrane::Reference Membrane::compute_reference(const Shape& S, const double* xref) {
  const int64_t nv = S.ref.nverts(), nt = S.ref.ntris();
  const TriMesh& ref = S.ref;
  const std::vector<int32_t>& ea = S.ea, &eb = S.eb, &ec = S.ec, &ed = S.ed, &tedge = S.tedge;
  for (int64_t i = 0; i < 3 * nv; ++i)
    if (!std::isfinite(xref[i]))
      fail(LBIB_EINVAL, "Membrane reference: vertex ", i / 3, " has a non-finite coordinate ",
           xref[i]);
  Reference r;
  r.h11.resize(sz(nt));
  r.h12.resize(sz(nt));
  r.h22.resize(sz(nt));
  r.inv_det.resize(sz(nt));
  r.area.resize(sz(nt));
  const int32_t* tri = ref.tri.data();
  for (int64_t t = 0; t < nt; ++t) {
    const double* a = xref + 3 * sz(tri[3 * t]);
    const double* b = xref + 3 * sz(tri[3 * t + 1]);
    const double* c = xref + 3 * sz(tri[3 * t + 2]);
    double g11 = 0, g12 = 0, g22 = 0;
    for (int k = 0; k < 3; ++k) {
      const double e1 = b[k] - a[k], e2 = c[k] - a[k];
      g11 += e1 * e1;
      g12 += e1 * e2;
      g22 += e2 * e2;
    }
    const double det = g11 * g22 - g12 * g12;
    if (!(det > 1e-24 * std::max(g11, g22) * std::max(g11, g22)))
      fail(LBIB_EINVAL, "Membrane reference: triangle ", t, " (", tri[3 * t], ", ", tri[3 * t + 1],
           ", ", tri[3 * t + 2], ") has zero area");
    r.h11[sz(t)] = g22 / det;
    r.h12[sz(t)] = -g12 / det;
    r.h22[sz(t)] = g11 / det;
    r.inv_det[sz(t)] = 1.0 / det;
    r.area[sz(t)] = 0.5 * std::sqrt(det);
    r.total_area += r.area[sz(t)];
  }
  if (nt > 0) r.volume = enclosed_volume(ref, xref);
  const size_t ne = ea.size();
  r.cos0.resize(ne);
  r.sin0.resize(ne);
  for (size_t i = 0; i < ne; ++i) {
    const double* a = xref + 3 * sz(ea[i]);
    const double* b = xref + 3 * sz(eb[i]);
    const double* c = xref + 3 * sz(ec[i]);
    const double* d = xref + 3 * sz(ed[i]);
    double e[3], u[3], w[3];
    for (int k = 0; k < 3; ++k) {
      e[k] = b[k] - a[k];
      u[k] = c[k] - a[k];
      w[k] = d[k] - a[k];
    }
    dihedral(e, u, w, r.cos0[i], r.sin0[i]);
    // normalise against round-off so that the reference is exactly stress-free
    const double h = std::hypot(r.cos0[i], r.sin0[i]);
    r.cos0[i] /= h;
    r.sin0[i] /= h;
  }
  r.cos0t.resize(tedge.size());
  r.sin0t.resize(tedge.size());
  for (size_t s = 0; s < tedge.size(); ++s) {
    r.cos0t[s] = r.cos0[sz(tedge[s])];
    r.sin0t[s] = r.sin0[sz(tedge[s])];
  }
  return r;
}

void Membrane::set_reference(const double* xref) {
  if (xref == nullptr) fail(LBIB_EINVAL, "set_reference: xref is NULL");
  auto sh = std::make_shared<Shape>(*shape_);  // the topology; the old one may be shared
  sh->r = compute_reference(*shape_, xref);
  sh->ref.x.assign(xref, xref + 3 * nverts());
  sh->fingerprint = fingerprint(sh->ref.tri, sh->ref.x);
  adopt(std::move(sh));
}

void Membrane::set_reference_shared(const Membrane& other) {
  if (other.shape_->ref.tri != shape_->ref.tri || other.nverts() != nverts())
    fail(LBIB_EINVAL, "set_reference_shared: the other membrane has other triangles");
  adopt(other.shape_);
}

void Membrane::adopt(std::shared_ptr<const Shape> shape) {
  if (moduli_.kv > 0 && !(shape->r.volume > 0))
    fail(LBIB_EINVAL, "set_reference: the reference volume is ", shape->r.volume,
         ", but kv > 0 needs a positive one");
  shape_ = std::move(shape);
}

Membrane Membrane::sharing_reference(const Membrane& other) {
  Membrane m(other);
  m.moduli_ = Moduli{};
  return m;
}

bool Membrane::has_reference(const std::vector<int32_t>& tri, const std::vector<double>& xref,
                             uint64_t fp) const {
  // bitwise, not ==: the reference data are a function of the bits (−0.0 ≠ 0.0 here)
  const Shape& S = *shape_;
  return S.fingerprint == fp && S.ref.tri.size() == tri.size() && S.ref.x.size() == xref.size() &&
         std::memcmp(S.ref.tri.data(), tri.data(), tri.size() * sizeof(int32_t)) == 0 &&
         std::memcmp(S.ref.x.data(), xref.data(), xref.size() * sizeof(double)) == 0;
}

uint64_t Membrane::fingerprint(const std::vector<int32_t>& tri, const std::vector<double>& xref) {
  // FNV-1a over 8-byte words of both arrays, the last word zero-padded (a filter
  // before the bitwise comparison, not a proof of equality)
  uint64_t h = 14695981039346656037ull;
  auto mix = [&h](const void* data, size_t bytes) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < bytes; i += 8) {
      uint64_t w = 0;
      std::memcpy(&w, b + i, std::min<size_t>(8, bytes - i));
      h = (h ^ w) * 1099511628211ull;
      h ^= h >> 29;
    }
  };
  const uint64_t nt = tri.size(), nx = xref.size();
  mix(&nt, sizeof nt);
  mix(tri.data(), tri.size() * sizeof(int32_t));
  mix(&nx, sizeof nx);
  mix(xref.data(), xref.size() * sizeof(double));
  return h;
}

void Membrane::set_moduli(const Moduli& m) {
  if (m.law != StrainLaw::None && m.law != StrainLaw::Skalak && m.law != StrainLaw::NeoHookean)
    fail(LBIB_EINVAL, "set_moduli: unknown strain law ", static_cast<int>(m.law));
  const std::pair<const char*, double> keys[] = {
      {"ks", m.ks}, {"kalpha", m.kalpha}, {"kb", m.kb}, {"kv", m.kv}, {"ka", m.ka}};
  for (const auto& kv : keys)
    if (!(std::isfinite(kv.second) && kv.second >= 0))
      fail(LBIB_EINVAL, "set_moduli: ", kv.first, " = ", kv.second, " must be finite and >= 0");
  if (ntris() == 0) {
    for (const auto& kv : keys)
      if (kv.second > 0)
        fail(LBIB_EINVAL, "set_moduli: ", kv.first, " = ", kv.second,
             " needs a triangulated surface, but the mesh has no triangles");
  }
  if (m.kv > 0 && !(reference_volume() > 0))
    fail(LBIB_EINVAL, "set_moduli: kv = ", m.kv, " needs a positive reference volume, but it is ",
         reference_volume());
  if (m.ka > 0 && !(reference_area() > 0))
    fail(LBIB_EINVAL, "set_moduli: ka = ", m.ka, " needs a positive reference area");
  moduli_ = m;
}

bool Membrane::strain_active() const {
  return (moduli_.law == StrainLaw::Skalak && (moduli_.ks > 0 || moduli_.kalpha > 0)) ||
         (moduli_.law == StrainLaw::NeoHookean && moduli_.ks > 0);
}

bool Membrane::active() const {
  return strain_active() || moduli_.kb > 0 || moduli_.kv > 0 || moduli_.ka > 0;
}

void Membrane::add_forces(const double* x, double* F) const {
  const int64_t nt = ntris(), nv = nverts();
  const bool strain = strain_active(), vol = moduli_.kv > 0, area = moduli_.ka > 0,
             bend = moduli_.kb > 0;
  if (nt == 0 || !(strain || vol || area || bend)) return;
  const TriMesh& ref = shape_->ref;
  const Reference& rf = shape_->r;
  const double o[3] = {x[0], x[1], x[2]};
  Scratch& sc = scratch();
  sc.reserve(nt, nv);
  double cv = 0, ca = 0;
  if (vol || area || bend) {
    double acc_v[kLanes] = {}, acc_a[kLanes] = {};  // 8-lane partial sums of 6V and 2A
    alignas(64) double p[9][kBlock];
    alignas(64) double nrm[kBlock];
    alignas(64) double nh[3][kBlock];
    alignas(64) double va[2][kBlock];
    for (int64_t t0 = 0; t0 < nt; t0 += kBlock) {
      const int n = static_cast<int>(std::min<int64_t>(kBlock, nt - t0));
      const size_t s = sz(t0);
      gather_corners(ref.tri.data(), t0, n, x, p);
      prep_normsq(n, p, nrm);
      sqrt_row(nrm, n);
      prep_block(n, p, o, nrm, sc.q + s, nh, va[0], va[1]);
      if (bend) {
        for (int c = 0; c < 3; ++c) std::copy(nh[c], nh[c] + n, sc.nh + sz(c * nt) + s);
        store_normals(n, nh, sc.nh4 + 4 * s);
      }
      accumulate(acc_v, va[0], n);
      accumulate(acc_a, va[1], n);
    }
    const double V = lane_sum(acc_v) / 6.0, A = lane_sum(acc_a) / 2.0;
    if (vol) cv = -moduli_.kv * (V - rf.volume) / rf.volume / 6.0;
    if (area) ca = -moduli_.ka * (A - rf.total_area) / rf.total_area / 2.0;
  }
  std::fill(sc.acc4, sc.acc4 + 4 * nv, 0.0);
  ForcePass fp{};
  fp.tri = ref.tri.data();
  fp.nbr = shape_->tnbr.data();
  fp.nt = nt;
  fp.x = x;
  fp.o = o;
  fp.h11 = rf.h11.data();
  fp.h12 = rf.h12.data();
  fp.h22 = rf.h22.data();
  fp.inv_det = rf.inv_det.data();
  fp.area0 = rf.area.data();
  fp.cos0t = rf.cos0t.data();
  fp.sin0t = rf.sin0t.data();
  fp.cv = cv;
  fp.ca = ca;
  fp.kb = moduli_.kb;
  fp.nh = sc.nh;
  fp.q = sc.q;
  fp.nh4 = sc.nh4;
  fp.acc4 = sc.acc4;
  if (!strain)
    force_pass_any(NoLaw{}, fp, vol, area, bend);
  else if (moduli_.law == StrainLaw::Skalak)
    force_pass_any(SkalakLaw{moduli_.ks, moduli_.kalpha}, fp, vol, area, bend);
  else
    force_pass_any(NeoHookeanLaw{moduli_.ks}, fp, vol, area, bend);
  add_accumulator(nv, sc.acc4, F);
}

Energies Membrane::energies(const double* x) const {
  Energies en;
  const int64_t nt = ntris();
  const TriMesh& ref = shape_->ref;
  const Reference& rf = shape_->r;
  const std::vector<int32_t>& ea = shape_->ea, &eb = shape_->eb, &ec = shape_->ec, &ed = shape_->ed;
  const int32_t* tri = ref.tri.data();
  alignas(64) double p[9][kBlock];
  const double o[3] = {nverts() > 0 ? x[0] : 0.0, nverts() > 0 ? x[1] : 0.0,
                       nverts() > 0 ? x[2] : 0.0};
  const bool strain = strain_active();
  const SkalakLaw sk{moduli_.ks, moduli_.kalpha};
  const NeoHookeanLaw nh{moduli_.ks};
  double v6 = 0, a2 = 0;
  if (strain || moduli_.kv > 0 || moduli_.ka > 0) {
    for (int64_t t0 = 0; t0 < nt; t0 += kBlock) {
      const int n = static_cast<int>(std::min<int64_t>(kBlock, nt - t0));
      gather_triangles(tri, t0, n, x, o, p);
      if (strain) {
        const size_t s = sz(t0);
        en.strain += moduli_.law == StrainLaw::Skalak
                         ? strain_energy_block(sk, n, &rf.h11[s], &rf.h12[s], &rf.h22[s],
                                               &rf.inv_det[s], &rf.area[s], p)
                         : strain_energy_block(nh, n, &rf.h11[s], &rf.h12[s], &rf.h22[s],
                                               &rf.inv_det[s], &rf.area[s], p);
      }
      volume_area_block(n, p, v6, a2);
    }
  }
  if (moduli_.kv > 0) {
    const double dv = v6 / 6.0 - rf.volume;
    en.volume = 0.5 * moduli_.kv * dv * dv / rf.volume;
  }
  if (moduli_.ka > 0) {
    const double da = a2 / 2.0 - rf.total_area;
    en.area = 0.5 * moduli_.ka * da * da / rf.total_area;
  }
  if (moduli_.kb > 0) {
    const size_t ne = ea.size();
    double sum = 0;
    for (size_t i = 0; i < ne; ++i) {
      const double* a = x + 3 * sz(ea[i]);
      const double* b = x + 3 * sz(eb[i]);
      const double* c = x + 3 * sz(ec[i]);
      const double* d = x + 3 * sz(ed[i]);
      double e[3], u[3], w[3], cs, sn;
      for (int k = 0; k < 3; ++k) {
        e[k] = b[k] - a[k];
        u[k] = c[k] - a[k];
        w[k] = d[k] - a[k];
      }
      dihedral(e, u, w, cs, sn);
      sum += 1.0 - (cs * rf.cos0[i] + sn * rf.sin0[i]);
    }
    en.bending = moduli_.kb * sum;
  }
  return en;
}

}  // namespace lbib::membrane
