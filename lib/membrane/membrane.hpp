// Constitutive model of one closed membrane mesh: in-plane strain (Skalak or
// neo-Hookean, linear finite elements), bending on dihedral angles, and global
// volume and area constraints. Forces are the exact negative gradient of the
// discrete energies below (no finite differences), so energy and forces are
// consistent to round-off. docs/membrane.md derives every form.
//
// Discrete energies (x: current positions; reference quantities carry a 0):
//
// Strain, per triangle t with reference edge vectors E1 = X_b − X_a, E2 = X_c − X_a
// and current ones e1, e2. With the reference metric G0 = [Ei·Ej] and the current
// one G = [ei·ej], the right Cauchy–Green tensor of the in-plane deformation has
//   λ1² + λ2² = tr(G0⁻¹ G),   λ1² λ2² = det G / det G0 = (A_t / A0_t)²,
// identical to rotating the deformed triangle into the plane of the reference and
// taking the 2×2 deformation gradient (Krüger 2012, Charrier et al. 1989), but free
// of any frame. I1 = λ1² + λ2² − 2, I2 = λ1² λ2² − 1,
//   E_S = Σ_t A0_t w(I1, I2),
//   Skalak:      w = κS/12 (I1² + 2 I1 − 2 I2) + κα/12 I2²
//   neo-Hookean: w = κS/6 (λ1² + λ2² + 1/(λ1² λ2²) − 3) = κS/6 (I1 − 1 + 1/(1 + I2))
// (the 2D neo-Hookean law (Gs/2)(λ1² + λ2² + λ1⁻²λ2⁻² − 3) with Gs = κS/3, the same
// small-deformation shear modulus as Skalak's; κα is not used by it).
//
// Bending, per interior edge e = (a, b) of triangles (a, b, c) and (b, a, d), with
// the signed angle θ_e between the outward normals N1 = (x_b − x_a) × (x_c − x_a)
// and N2 = (x_d − x_a) × (x_b − x_a), positive where the surface is convex:
//   cos θ = N̂1·N̂2,  sin θ = (N̂1 × N̂2)·ê,  ê = (x_b − x_a)/|x_b − x_a|,
//   E_B = κB Σ_e [1 − cos(θ_e − θ0_e)]       (θ0 from the reference shape)
// ≈ (κB/2) Σ (θ − θ0)² for small deviations; on a fine triangulation of a sphere
// this corresponds to the Helfrich modulus κ = (√3/2) κB (Gompper & Kroll 1996;
// Fedosov et al. 2010). Its gradient sin(θ − θ0)·∂θ/∂x never divides by sin θ, so
// it is smooth at θ = 0 and through θ = ±π.
//
// Volume and area:
//   E_V = κV/2 (V − V0)²/V0,  V = Σ_t (1/6) x_a·(x_b × x_c)
//   E_A = κA/2 (A − A0)²/A0,  A = Σ_t |(x_b − x_a) × (x_c − x_a)|/2
//
// Every term is invariant under rigid motions, so the internal forces of each term
// sum to zero force and zero torque.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "membrane/generators.hpp"
#include "membrane/geometry.hpp"
#include "membrane/mesh.hpp"

namespace lbib::membrane {

enum class StrainLaw { None, Skalak, NeoHookean };

struct Moduli {
  StrainLaw law = StrainLaw::None;
  double ks = 0;      // κS: surface shear modulus is κS/3 (both laws)
  double kalpha = 0;  // κα: Skalak area-dilation term (unused by neo-Hookean)
  double kb = 0;      // κB: bending
  double kv = 0;      // κV: global volume
  double ka = 0;      // κA: global area
};

struct Energies {
  double strain = 0, bending = 0, volume = 0, area = 0;
  double total() const { return strain + bending + volume + area; }
};

class Membrane {
 public:
  // The reference (stress-free) shape is this mesh. The mesh must be closed and
  // oriented (run validate_surface first); a mesh without triangles is accepted but
  // then takes no modulus. Throws Error(LBIB_EINVAL) for an unpaired or
  // inconsistently oriented edge or a zero-area reference triangle.
  explicit Membrane(const TriMesh& reference);

  // Another reference shape (3·nverts values, same topology). Throws
  // Error(LBIB_EINVAL) for non-finite values or a zero-area triangle; on a throw the
  // previous reference is kept.
  void set_reference(const double* xref);
  // set_reference() to other's reference shape without computing it again: this
  // membrane then reads other's reference data. Throws Error(LBIB_EINVAL) unless
  // other has the same triangles, and as set_reference() for κV.
  void set_reference_shared(const Membrane& other);

  // Throws Error(LBIB_EINVAL, "... ks = -1 ...") naming the key for a non-finite or
  // negative modulus, an unknown law, any non-zero modulus on a mesh without
  // triangles, or κV > 0 with a non-positive reference volume. Unused values (κS, κα
  // without a law, κα with neo-Hookean) are kept but cost nothing.
  void set_moduli(const Moduli& moduli);
  const Moduli& moduli() const { return moduli_; }

  bool strain_active() const;
  bool active() const;  // any term on

  // F += −dE/dx (3·nverts values each) for every term whose modulus is non-zero; a
  // term with zero modulus does no work. Thread-safe: the only scratch
  // is thread_local (8·ntris + 4·nverts doubles per thread, kept for the largest
  // mesh the thread has seen). Deterministic: the same bits on every call.
  void add_forces(const double* x, double* F) const;
  Energies energies(const double* x) const;

  const TriMesh& topology() const { return shape_->ref; }  // positions = the reference shape
  int64_t nverts() const { return shape_->ref.nverts(); }
  int64_t ntris() const { return shape_->ref.ntris(); }
  int64_t nedges() const { return static_cast<int64_t>(shape_->ea.size()); }
  double reference_volume() const { return shape_->r.volume; }
  double reference_area() const { return shape_->r.total_area; }

  // Sharing of the reference data between meshes of one cell type. A membrane with
  // other's topology and reference shape that reads other's reference data (not a
  // copy; neither sees the other's later set_reference) and has no moduli.
  static Membrane sharing_reference(const Membrane& other);
  bool shares_reference_with(const Membrane& other) const { return shape_ == other.shape_; }
  // Whether this membrane's triangles and reference coordinates are bitwise tri
  // (3·ntris indices) and xref (3·nverts values): then its reference data are the
  // bits Membrane(TriMesh{xref, tri}) would compute. fp = fingerprint(tri, xref).
  bool has_reference(const std::vector<int32_t>& tri, const std::vector<double>& xref,
                     uint64_t fp) const;
  static uint64_t fingerprint(const std::vector<int32_t>& tri, const std::vector<double>& xref);
  uint64_t reference_fingerprint() const { return shape_->fingerprint; }
  // Membranes holding this one's reference data, itself included (the owners of
  // membranes, the meshes of a simulation, hold no other copies of them).
  int64_t reference_users() const { return static_cast<int64_t>(shape_.use_count()); }

 private:
  struct Reference {
    std::vector<double> h11, h12, h22;  // G0⁻¹ per triangle
    std::vector<double> inv_det;        // 1 / det G0 = 1 / (2 A0)²
    std::vector<double> area;           // A0 per triangle
    std::vector<double> cos0, sin0;     // reference dihedral angle per edge
    std::vector<double> cos0t, sin0t;   // the same per triangle edge, at k·ntris + t
    double volume = 0, total_area = 0;
  };
  // Topology and reference data, immutable once built. Membranes made by
  // sharing_reference() hold the same Shape, so cells of one type read one copy
  // (~370 bytes per vertex; add_forces reads up to ~220 of them at every call).
  // set_reference() builds a new Shape for this membrane only.
  struct Shape {
    TriMesh ref;  // positions = the reference shape
    // edges: T1 = (a, b, c) traverses a→b, T2 = (b, a, d)
    std::vector<int32_t> ea, eb, ec, ed;
    // Per triangle t and local edge k (from corner k to corner k+1), at k·ntris + t:
    // the edge's index and the triangle on its other side (for add_forces).
    std::vector<int32_t> tedge, tnbr;
    Reference r;
    uint64_t fingerprint = 0;  // of ref (triangles and coordinates)
  };
  static Reference compute_reference(const Shape& s, const double* xref);
  // The reference both set_reference forms end in: refused (nothing changed) if κV > 0
  // and its volume is not positive.
  void adopt(std::shared_ptr<const Shape> shape);

  std::shared_ptr<const Shape> shape_;
  Moduli moduli_;
};

}  // namespace lbib::membrane
