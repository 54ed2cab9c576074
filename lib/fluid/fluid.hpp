// D3Q19 lattice Boltzmann fluid on one block with a ghost layer.
//
// Storage: structure of arrays, one population set (AA pattern, in-place streaming).
// Slot q of padded cell g is f[q*G + g] (G = padded cell count). Populations are
// stored shifted by their rest weight, f~_q = f_q - w_q, so that round-off in float
// storage acts on the small deviation from the reference state rather than on O(1)
// values; every moment below adds the weights back.
//
// AA pattern (Bailey et al. 2009): the parity of the step count says where the
// populations of a cell x are found.
//   parity 0 (natural):  population q of x in slot (q, x).
//   parity 1 (swapped):  population q of x in slot (opp q, x - c_q).
// A step at parity 0 reads a cell's own 19 slots and writes its post-collision
// population q into (opp q, x); a step at parity 1 reads the 19 neighbour slots and
// writes post-collision q into (q, x + c_q), which brings the set back to natural.
// Either way a cell reads and writes the same 19 slots and no two cells share one,
// so the step is in place, race-free and moves 2·19 values per cell (no second set,
// no write-allocate traffic). Periodic neighbours are addressed wrapped; the ghost
// layer holds only wall slots. The parity is state: checkpoints save it.
//
// Boundaries: each face is periodic, a resting wall or a moving wall; interior
// cells may be solid. Walls and solids use halfway bounce-back on the links that
// cross them, so a wall lies half a spacing beyond the last fluid node. A link
// (x, q) whose neighbour x + c_q is a wall or solid keeps its bounce-back value in
// the wall-side slot (q, x + c_q) between a parity-0 and a parity-1 step.
//
// Walls normal to x: the value of a link into one (the population from the wall of
// an end cell of a row) has its natural slot in the ghost column of another row at
// parity 1, often in the next plane, and at parity 0 in a line of its own row that a
// parity-1 step reaches only with a later row. Each step stored these single values
// into lines the sweep had not reached, and that cost 17 % of a closed box's float
// step on one thread (measured by leaving those moves out). Between steps they are
// kept in xwall_ instead, 5 per row end in row order: the population of end cell x
// whose link q meets the wall at xwall_slot(row, q). A step copies them into the
// slots its row reads just before the row runs, and back after. That holds while
// xwall_live_; anything that reads or writes the raw populations gets the natural
// layout (populations() puts the values back), and the next step takes them again.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "fluid/grid.hpp"

namespace lbib::fluid {

enum class Collision : int { BGK = 0, TRT = 1, MRT = 2 };
enum class BcKind : int { Periodic = 0, Wall = 1, MovingWall = 2 };

struct FaceBc {
  BcKind kind = BcKind::Periodic;
  std::array<double, 3> u{0.0, 0.0, 0.0};
};

// Relaxation rates of the MRT collision on the orthogonal D3Q19 moments of
// d'Humières, Ginzburg, Krafczyk, Lallemand & Luo, Phil. Trans. R. Soc. A 360 (2002)
// 437, ordered (ρ, e, ε, jx, qx, jy, qy, jz, qz, 3pxx, 3πxx, pww, πww, pxy, pyz, pxz,
// mx, my, mz), with the equilibria of the second-order polynomial feq (which are the
// paper's: e = −11ρ + 19 j²/ρ, ε = 3ρ − 11/2 j²/ρ, q = −2/3 j, π = −p/2, m = 0).
// The five viscous moments pxx, pww, pxy, pyz, pxz relax at 1/τ (that is what sets
// ν = (τ − 1/2)/3); ρ and j are conserved (their rate does not matter with Guo
// forcing). The others are free; the defaults are the paper's values:
//   s_e    energy e = Σ(19c² − 30)f: the bulk viscosity ζ = (2/9)(1/s_e − 1/2)
//          (BGK's ζ = 2ν/3 is s_e = 1/τ); 1.19
//   s_eps  energy square ε; 1.4
//   s_q    energy flux q = Σ(5c² − 9)c f; 1.2. A value <= 0 takes the TRT odd rate
//          1/(1/2 + Λ/(τ − 1/2)) of Relaxation::magic, which keeps the halfway
//          bounce-back wall where TRT has it (viscosity-independent), but that rate
//          tends to 0 as τ → 1/2 and the step loses TRT's weakness there too.
//   s_pi   fourth-order πxx, πww; 1.4
//   s_m    third-order mx, my, mz; 1.98
// With every free rate equal to 1/τ (even) or to the TRT odd rate (q, m) the MRT
// step is the TRT step (to round-off: the compiler may fuse the shared part
// differently).
struct MrtRates {
  double s_e = 1.19;
  double s_eps = 1.4;
  double s_q = 1.2;
  double s_pi = 1.4;
  double s_m = 1.98;
};

struct Relaxation {
  Collision collision = Collision::TRT;
  double tau = 1.0;           // relaxation time of the shear (even, viscous) moments
  double magic = 3.0 / 16.0;  // TRT Λ = (τ+ − 1/2)(τ− − 1/2)
  MrtRates mrt;               // used by Collision::MRT only
  // Thermal fluctuations (BGK and TRT only; fluid.cpp, thermal_noise_row): kT in
  // lattice units (0: none, the deterministic step), the seed of the random
  // numbers and the number of the step about to be taken (they are a function of
  // seed, step, cell and direction alone: the same for any thread count or split).
  double kT = 0.0;
  uint64_t seed = 0;
  uint64_t noise_step = 0;
};

// Kinematic viscosity of the lattice fluid for a relaxation time τ.
inline double viscosity(double tau) { return (tau - 0.5) / 3.0; }

// Told, during a step (Fluid::step with a hook), of each z plane whose populations
// at the new time are final, while they are still in the caches: the step then
// gives each thread one slab [z0, z1) of planes (instead of rows handed out
// dynamically) and calls plane(z, z0, z1) on that thread for every plane z of its
// slab exactly once. The planes strictly inside the slab come in increasing order,
// each as soon as the plane above it is stepped; the slab's first and last planes
// (whose neighbours other threads step) come after every thread has finished
// stepping. Inside the call, Fluid::new_row_moments() reads the new state; nothing
// may step or write the populations. (The immersed boundary coupling computes
// u(t+1) and gathers it at the nodes here: one pass over the lattice instead of
// two, lib/sim/coupling.cpp.)
//
// Before a thread steps its slab, begin(z0, z1); before it steps plane z,
// before(z, z0, z1): these may write the rows of the force field of the planes of
// the slab not yet stepped (the step reads a plane's force rows when it steps it).
//
// team(n) is called once per step by the first thread of the team (in no set
// order with the other threads' calls): n threads share the planes (some slabs
// may be empty when nz < n).
//
// slab(t, n, nz, z0, z1) gives thread t of n its slab (called by that thread; the
// slabs must be disjoint, in thread order, and cover [0, nz)); the default is the
// even split t·nz/n. began(t, n, seconds): the seconds thread t spent in begin();
// timed(t, n, z, seconds): after thread t stepped plane z of its slab, the seconds
// since its previous began() or timed() call (before(z), the rows, plane(z − 1)),
// so that a hook can balance the next step's split by the planes' costs. The work
// after the barrier (the slab's first and last planes told final) is in neither.
// waited(t, n, seconds): the seconds thread t waited at that barrier.
// The first plane of slab t of the even split of nz planes into n slabs (t = n: nz).
inline int64_t even_cut(int t, int n, int64_t nz) { return int64_t(t) * nz / n; }
struct PlaneHook {
  virtual void team(int n) { (void)n; }
  virtual void slab(int t, int n, int64_t nz, int64_t& z0, int64_t& z1) {
    z0 = even_cut(t, n, nz);
    z1 = even_cut(t + 1, n, nz);
  }
  virtual void began(int t, int n, double seconds) { (void)t, (void)n, (void)seconds; }
  virtual void timed(int t, int n, int64_t z, double seconds) { (void)t, (void)n, (void)z, (void)seconds; }
  virtual void waited(int t, int n, double seconds) { (void)t, (void)n, (void)seconds; }
  virtual void begin(int64_t z0, int64_t z1) { (void)z0, (void)z1; }
  virtual void before(int64_t z, int64_t z0, int64_t z1) { (void)z, (void)z0, (void)z1; }
  virtual void plane(int64_t z, int64_t z0, int64_t z1) = 0;

 protected:
  ~PlaneHook() = default;
};

template <class Real>
class Fluid {
 public:
  explicit Fluid(const Grid& grid);

  const Grid& grid() const { return grid_; }

  void set_faces(const std::array<FaceBc, 6>& faces);
  const std::array<FaceBc, 6>& faces() const { return faces_; }
  // Interior solid mask, one byte per cell (nonzero = solid).
  void set_solid(const std::vector<uint8_t>& solid);
  const std::vector<uint8_t>& solid() const { return solid_; }
  bool is_fluid(int64_t cell) const { return solid_[static_cast<size_t>(cell)] == 0; }
  int64_t fluid_cells() const { return fluid_cells_; }

  // Sets every fluid cell to the equilibrium of (rho, u); either may be nullptr,
  // meaning the current value of that moment is kept (with force F of `force`,
  // AoS 3 per cell, nullptr = zero, entering the current velocity's half shift).
  void init_equilibrium(const double* rho, const double* u, const double* force);

  // One collision (with Guo forcing) and streaming step. `force` is the total force
  // density, AoS 3 per interior cell, or nullptr to apply `body` uniformly.
  // Returns -1, or the first cell whose density was found non-finite or non-positive;
  // then the step is abandoned and the populations are those found (not advanced).
  // (In place, the step cannot be undone once written: each step checks that its
  // results bound every next density away from 0 and infinity, and only when that
  // cheap test fails does the next step scan the densities before writing.)
  int64_t step(const Relaxation& relax, const double* force, const double body[3], int threads);

  // The same, telling `hook` of each plane of the new state as it becomes final
  // (PlaneHook above); nullptr: the step above.
  int64_t step(const Relaxation& relax, const double* force, const double body[3], int threads, PlaneHook* hook);

  // Density and velocity u = (Σ f c + F/2)/ρ of interior cell `cell`.
  void moments(int64_t cell, const double F[3], double& rho, double u[3]) const;
  // ρ and u as moments() for every fluid cell of row (y, z), into rho[x] and
  // u[3x .. 3x+2] (either may be nullptr); F: the row's force field (AoS, 3 per cell)
  // or nullptr for f0 on every cell. Vectorised along the row with the slot mapping
  // resolved once per row, and the same arithmetic and order as moments(), so the
  // values are identical (the IBM's interpolation, the guards, the output fields).
  // Only the cells [x_lo, x_hi) of the row if given (rho, u and F still indexed by x).
  void row_moments(int64_t y, int64_t z, const double* F, const double f0[3], double* rho, double* u,
                   int64_t x_lo = 0, int64_t x_hi = -1) const;
  // row_moments() of the state a step in progress is writing, for a PlaneHook.
  void new_row_moments(int64_t y, int64_t z, const double* F, const double f0[3], double* rho, double* u,
                       int64_t x_lo = 0, int64_t x_hi = -1) const;
  // new_row_moments() of u only, on the cells of the blocks set in `blocks` (bit b:
  // cells [b·2^shift, (b+1)·2^shift) of the row, clipped to nx): the same values,
  // with the row's slot addressing set up once for all of them.
  void new_row_moments_blocks(int64_t y, int64_t z, const double* F, const double f0[3], double* u, uint64_t blocks,
                              int shift) const;
  // The same for the whole lattice (rho: 1 per cell, u: 3 per cell, each may be
  // nullptr; F: 3 per cell or nullptr); solid cells get ρ = 0 and u = 0.
  void macroscopic(const double* F, const double f0[3], double* rho, double* u, int threads) const;
  // Σ f and Σ f c over all fluid cells (with the rest weights added back).
  void totals(double& mass, double momentum[3]) const;
  // True if every population of every fluid cell is finite.
  bool all_finite() const;

  // Shifted population f~_q of interior cell `cell`, wherever the parity keeps it.
  Real population(int64_t cell, int q) const { return pop(cell_to_ghost(cell), q); }

  // Raw populations (for checkpoints), size 19 * padded cells, laid out as the
  // parity says: a checkpoint saves and restores both. (The x walls' values are put
  // back into their natural slots first; the const form does that too, which
  // changes no population, so two threads must not call it at once.) A reference
  // from the non-const form is good for writing until the next step only: a step
  // keeps the x walls' values apart again, so call it anew after one.
  std::vector<Real>& populations() {
    retire_xwall();
    suspect_ = true;  // written from outside: scan before the next step
    return f_;
  }
  const std::vector<Real>& populations() const {
    if (xwall_live_) sync_xwall(false);
    return f_;
  }
  // Tests only: takes the state as good without the scan before the next step, so
  // that the step's own density check (its backstop, which no state written through
  // the public interface reaches) is what meets a bad input.
  void trust_state_for_test() { suspect_ = false; }
  int parity() const { return parity_; }
  void set_parity(int parity) {
    retire_xwall();
    parity_ = parity & 1;
  }

  // Bytes of lattice state per cell (populations of the padded block, flags, masks,
  // and per-row tables), for the benchmark's memory report.
  double bytes_per_cell() const;

 private:
  void rebuild_flags();
  template <Collision C, bool HasField, bool Thermal>
  bool step_impl(const Relaxation& relax, const double* force, const double body[3], int threads,
                 PlaneHook* hook, int64_t& bad);
  void row_moments_at(int parity, int64_t y, int64_t z, const double* F, const double f0[3], double* rho, double* u,
                      int64_t x_lo, int64_t x_hi) const;
  // spans: nspans pairs [lo, hi) of cells of the row.
  void row_moments_spans(int parity, int64_t y, int64_t z, const double* F, const double f0[3], double* rho, double* u,
                         const int64_t* spans, int nspans) const;
  int64_t scan_densities(int threads) const;
  int64_t first_bad_cell() const;
  int64_t cell_to_ghost(int64_t cell) const {
    const auto& gr = grid_;
    const int64_t z = cell / (gr.nx * gr.ny), y = (cell / gr.nx) % gr.ny, x = cell % gr.nx;
    return gr.gcell(x, y, z);
  }
  // Padded index of the neighbour x + c_q of padded interior cell g, or of the cell
  // (x, y, z), wrapped on periodic axes (a ghost cell only beyond a wall).
  int64_t neighbour(int64_t g, int q) const;
  int64_t neighbour(int64_t x, int64_t y, int64_t z, int q) const;
  // Slot of population q of padded interior cell g at the current parity.
  int64_t slot(int64_t g, int q) const;
  // Where population q of a row's cell x is read at `parity`: slot row_offset + the
  // cell's padded index, in every row away from the y and z faces (inner_row), where
  // nothing wraps.
  int64_t row_offset(int parity, int q) const;
  // The same slot for a row at a y or z face at parity 1, where the rows it reads
  // from wrap (padded index of the row's x = 0 included).
  int64_t face_row_slot(int q, int64_t y, int64_t z) const;
  bool inner_row(int64_t y, int64_t z) const {
    return y > 0 && y < grid_.ny - 1 && z > 0 && z < grid_.nz - 1;
  }
  // Index in xwall_ of the value of row r's end cell (x = 0 if c_q < 0, else
  // nx − 1) whose link q meets the x wall.
  static int64_t xwall_slot(int64_t r, int q);
  // xwall_slot of population q of padded interior cell g, −1 unless it is kept there.
  int64_t xwall_index(int64_t g, int q) const;
  // Population q of padded interior cell g, wherever it is kept now.
  const Real& pop(int64_t g, int q) const {
    const int64_t t = xwall_index(g, q);
    return t >= 0 ? xwall_[static_cast<size_t>(t)] : f_[static_cast<size_t>(slot(g, q))];
  }
  Real& pop(int64_t g, int q) { return const_cast<Real&>(std::as_const(*this).pop(g, q)); }
  // Copies the x walls' values from their natural slots into xwall_ or back.
  void sync_xwall(bool into_xwall) const;
  // Puts them back and keeps the natural layout until the next step.
  void retire_xwall();

  Grid grid_;
  std::array<FaceBc, 6> faces_{};
  bool periodic_[3] = {true, true, true};
  std::vector<uint8_t> solid_;  // interior
  int64_t fluid_cells_ = 0;
  // Padded flags: 0 fluid, 1 resting wall or solid, 2 + face for a moving wall.
  std::vector<uint8_t> flag_;
  // Per row r = y + ny*z: fluid runs [x0, x1) in runs_[run_begin_[r] .. run_begin_[r+1]),
  // and the links into walls or solids in links_[link_begin_[r] .. link_begin_[r+1]):
  // cells [x0, x1) of the row whose link q meets a wall or solid of flag `flag`, the
  // neighbour of x0 at padded index nb0 and the next ones contiguous (so that the
  // bounce-back of a wall plane runs as a loop along x, not cell by cell).
  struct Run {
    int32_t x0, x1;
  };
  struct Link {
    int32_t x0, x1;
    int32_t q, flag;
    int64_t nb0;
  };
  // (links into walls normal to x are not in links_ but in xlinks_, below)
  std::vector<int64_t> run_begin_, link_begin_;
  std::vector<Run> runs_;
  std::vector<Link> links_;
  // Natural slot at `parity` of the value of single-cell link ln of the row whose
  // padded cell x = 0 is grow: where a parity-0 step reads it, or the wall side.
  int64_t link_slot(const Link& ln, int64_t grow, int parity) const;
  // The links into x walls (x1 = x0 + 1), apart, by row in the same way. (The step's
  // copies read them only in the rows at the y and z faces: elsewhere every fluid end
  // cell has the same 5, whose slots they take from a table of offsets per parity.
  // sync_xwall walks them all.)
  std::vector<int64_t> xlink_begin_;
  std::vector<Link> xlinks_;
  // (mutable: the const populations() puts the x walls' values back, which changes
  // no population)
  mutable std::vector<Real> f_;
  mutable std::vector<Real> xwall_;  // (empty while x is periodic)
  bool xwall_live_ = false;
  const Real* placed_ = nullptr;  // the buffer advised to use huge pages
  int parity_ = 0;
  bool suspect_ = true;  // the next step scans the densities first
};

extern template class Fluid<double>;
extern template class Fluid<float>;

}  // namespace lbib::fluid
