// Simulation: owns the lattice, the meshes and their models, and runs the time step
// in the order of DESIGN.md (forces, spreading, collision + streaming, macroscopic
// fields, interpolation, node update). Every setter validates before it changes
// anything and throws lbib::Error; lib/capi translates.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "fluid/fluid.hpp"
#include "ibm/coupling.hpp"
#include "membrane/membrane.hpp"
#include "sim/slab_balance.hpp"

namespace lbib::sim {

enum class Model : int { None = 0, Tether = 1, Skalak = 2, NeoHookean = 3 };

// Smallest LBIB_MESH_FRICTION (its inverse, the mobility, stays finite).
inline constexpr double kMinFriction = 1e-300;

// One immersed mesh: Lagrangian nodes, their forces and velocities.
struct Mesh {
  std::vector<double> x;         // positions, 3 per node (continuous: never wrapped)
  std::vector<double> v;         // node velocities of the last step (eq. 6.6)
  std::vector<double> vnext;     // the step in progress writes them here first
  std::vector<double> force;     // total node forces of the last step (model + host)
  std::vector<double> host;      // host forces, persist until set again; empty = none
  std::vector<double> scratch;   // node forces of the step in progress
  std::vector<double> anchor;    // tether anchors (LBIB_MODEL_TETHER)
  std::vector<int32_t> tri;      // triangles, 3 per triangle (may be empty: marker points)
  Model model = Model::None;
  double k_tether = 0.0;
  // Viscous coupling (seed section 6.4; docs/design.md): friction Γ of each node
  // (+inf: no slip, the IBM) and its mass m. With mass, `reaction` holds m (v(t) − v(t−1)),
  // the momentum the nodes took from the fluid in the last update, which the next
  // step's spreading gives back (empty when m = 0).
  double friction = std::numeric_limits<double>::infinity();
  double node_mass = 0.0;
  std::vector<double> reaction;
  // Constitutive model of a closed surface (null for marker points). Its moduli
  // are kept whatever the model; they act only under SKALAK / NEO_HOOKEAN.
  std::unique_ptr<membrane::Membrane> membrane;
  double volume0 = 0.0;  // volume when added (drift reports)
  double zlo = 0.0, zhi = 0.0;  // z extent of the nodes in the step in progress
  std::vector<int32_t> order;   // nodes in the order the coupling visits them (lib/sim/coupling.cpp)
  // Model forces of the last evaluation, held between evaluations when the
  // membrane interval is above 1 (empty otherwise), and whether they still stand
  // (cleared by anything that changes the model forces at given positions, or the
  // positions, from outside).
  std::vector<double> held;
  bool held_valid = false;

  int64_t nodes() const { return static_cast<int64_t>(x.size() / 3); }
  // Does the viscous coupling's update run (a friction, a mass, or a reaction still
  // owed to the fluid by a mass set back to 0)?
  bool viscous() const {
    return node_mass != 0.0 || friction != std::numeric_limits<double>::infinity() ||
           !reaction.empty();
  }
  int64_t triangles() const { return static_cast<int64_t>(tri.size() / 3); }
};

// Limits of the stability guards (see lbib_sim_step in include/lbib/lbib.h).
struct GuardLimits {
  int64_t interval = 100;
  bool rollback = true;
  double max_mach = 0.5;
  double density_min = 0.5, density_max = 2.0;
  double max_node_speed = 0.2;
  double max_stretch = 4.0;
};

// A cache-friendly visiting order of nodes at positions x (3 per node).
std::vector<int32_t> spatial_order(const std::vector<double>& x);

// The largest of `init` and value(i) over the nodes i in [0, n), by four independent
// chains of max (one chain waited ~4 cycles a node for the link before). Max is
// exact, so the order changes at most the sign of a zero; a NaN value is passed
// over, as by one chain.
template <class Value>
inline double node_max(int64_t n, double init, Value&& value) {
  double s[4] = {init, init, init, init};
  int64_t i = 0;
  for (; i + 4 <= n; i += 4)
    for (int l = 0; l < 4; ++l) s[l] = std::max(s[l], value(i + l));
  for (; i < n; ++i) s[0] = std::max(s[0], value(i));
  return std::max(std::max(s[0], s[1]), std::max(s[2], s[3]));
}

class Simulation {
 public:
  Simulation(int64_t nx, int64_t ny, int64_t nz);
  ~Simulation();

  const fluid::Grid& grid() const { return grid_; }
  int64_t step_count() const { return step_; }
  uint64_t generation() const { return generation_; }

  // Options (validated; see include/lbib/lbib.h for ranges).
  void set_tau(double tau);
  void set_collision(fluid::Collision c);
  void set_magic(double magic);
  void set_body_force(const std::array<double, 3>& f);
  void set_threads(int64_t n);
  void set_precision(int64_t p);
  void set_stencil(ibm::Stencil s);
  void set_membrane_interval(int64_t n);
  int64_t membrane_interval() const { return membrane_interval_; }
  // LBIB_OPT_SLAB_BALANCE: planes per thread of a coupled step by measured time.
  void set_slab_balance(bool on) { slab_balance_.enable(on); }
  bool slab_balance() const { return slab_balance_.enabled(); }
  // The current split of the planes of a coupled step (n + 1 cuts; empty before
  // the first such step); fix_slabs: a fixed split instead, for tests (slab_balance.hpp).
  const std::vector<int64_t>& slab_cuts() const { return slab_balance_.cuts(); }
  int64_t slab_steps() const { return slab_balance_.steps(); }  // steps on the split, timed (tests)
  void fix_slabs(std::vector<int64_t> cuts) { slab_balance_.fix(std::move(cuts)); }
  const fluid::Relaxation& relaxation() const { return relax_; }
  void set_temperature(double kT);
  [[noreturn]] static void refuse_thermal_mrt();
  void set_seed(int64_t seed);
  const std::array<double, 3>& body_force() const { return body_; }
  int threads() const { return threads_; }
  bool single_precision() const { return fluid_f_ != nullptr; }
  ibm::Stencil stencil() const { return stencil_; }

  void set_boundary(int face, fluid::BcKind kind, const double* velocity);
  // The velocity of a moving wall on `face` (0..5): finite, tangential, speed below
  // 0.3; throws Error(LBIB_EINVAL) naming what is wrong. (set_boundary and the
  // checkpoint load.)
  static void check_wall_velocity(int face, const double* velocity);
  const std::array<fluid::FaceBc, 6>& faces() const;
  void set_solid(const uint8_t* mask, int64_t len);

  void step(int64_t n);

  // Fields (lbib_field numbering).
  static int components(int field);
  void copy_field(int field, double* dst, int64_t len) const;
  void set_field(int field, const double* src, int64_t len);
  const double* view_field(int field, int64_t* len);

  // Meshes.
  // reference: the reference shape (3 per node, the mesh's topology), or null for x.
  // Meshes with the same triangles and bitwise the same reference coordinates share
  // one copy of the reference data (the generators pass the shape at the origin).
  int32_t add_mesh(std::vector<double> x, std::vector<int32_t> tri,
                   const std::vector<double>* reference = nullptr);
  void remove_mesh(int32_t id);
  const Mesh& mesh(int32_t id) const;
  const std::map<int32_t, Mesh>& meshes() const { return meshes_; }
  void set_mesh_model(int32_t id, int64_t model);
  void set_mesh_real(int32_t id, int key, double value);
  void set_mesh_coupling(int32_t id, Mesh& m, int key, double value);
  double get_mesh_real(int32_t id, int key) const;
  void set_mesh_forces(int32_t id, const double* f, int64_t len);
  void set_mesh_positions(int32_t id, const double* x, int64_t len);
  void set_mesh_velocities(int32_t id, const double* v, int64_t len);
  void set_mesh_anchors(int32_t id, const double* x, int64_t len);
  void set_mesh_reference(int32_t id, const double* x, int64_t len);
  // Model forces at the current positions (no host forces), into dst (3 per node).
  void eval_model_forces(int32_t id, double* dst, int64_t len) const;

  // Totals over fluid cells (mass, momentum Σ f c).
  void totals(double& mass, double momentum[3]) const;

  // Guards and self-report (lib/sim/guard.cpp).
  void set_guard_int(int key, int64_t value);
  void set_guard_real(int key, double value);
  const GuardLimits& guard() const { return guard_; }
  double report(int key) const;
  double mesh_diagnostic(int32_t id, int key) const;

  // Output and persistence (lib/sim/persist.cpp).
  void set_vtk_float64(bool on) { vtk_float64_ = on; touch(); }
  void set_vtk_compress(bool on) { vtk_compress_ = on; touch(); }
  bool vtk_float64() const { return vtk_float64_; }
  bool vtk_compress() const { return vtk_compress_; }
  // <prefix>.vti (fluid fields) and <prefix>_mesh<id>.vtp for each mesh.
  void write_vtk(const std::string& prefix) const;
  void save_checkpoint(const std::string& path) const;
  static std::unique_ptr<Simulation> load_checkpoint(const std::string& path);

 private:
  // Calls fn with the fluid of the current precision (the one dispatch per call).
  template <class Fn>
  decltype(auto) with_fluid(Fn&& fn) {
    if (fluid_f_) return fn(*fluid_f_);
    return fn(*fluid_d_);
  }
  template <class Fn>
  decltype(auto) with_fluid(Fn&& fn) const {
    if (fluid_f_) return fn(static_cast<const fluid::Fluid<float>&>(*fluid_f_));
    return fn(static_cast<const fluid::Fluid<double>&>(*fluid_d_));
  }
  Mesh& mesh_mut(int32_t id);
  // The membrane of a mesh other than `except` whose triangles and reference
  // coordinates are bitwise tri and xref (its reference data are the bits a new
  // copy would hold), or null.
  const membrane::Membrane* same_reference(const std::vector<int32_t>& tri, const std::vector<double>& xref,
                                           const Mesh* except) const;
  // A membrane of triangles tri and reference xref, without moduli: sharing the
  // reference data of same_reference() where there is one, else with its own.
  std::unique_ptr<membrane::Membrane> make_membrane(const std::vector<int32_t>& tri,
                                                    const std::vector<double>& xref) const;
  // Mesh ids by the fingerprint of their reference (meshes with a membrane), so that
  // finding a mesh to share with costs O(1) with many meshes; kept by add_mesh,
  // remove_mesh, set_mesh_reference and load_checkpoint (index_reference).
  std::unordered_multimap<uint64_t, int32_t> by_reference_;
  void index_reference(int32_t id, bool insert);
  void touch() { ++generation_; }
  void refuse_after_start(const char* what) const;
  bool force_field_active() const;
  void refresh_static_force();
  void write_static_force(int64_t c0, int64_t c1);
  void add_model_forces(const Mesh& m, double* F) const;
  void step_once();
  // IBM coupling of the step (lib/sim/coupling.cpp): the fluid step with meshes,
  // during which every mesh's scratch forces are spread into force_ plane by plane
  // just before the fluid reads them, and the velocity of the cells spreading wrote
  // is computed plane by plane and gathered at the nodes of the meshes whose planes
  // one thread stepped (returns the fluid's bad cell or -1, and the seconds the
  // threads spent spreading and interpolating, averaged over the threads);
  // spread_meshes: spreading before the step by z-plane ranges, one per thread
  // (where a mesh spans more planes than the axis has); interpolation of the other
  // meshes and the node update (returns the largest squared node speed).
  using MeshList = std::vector<std::pair<int32_t, Mesh*>>;  // (id, mesh) in id order
  void spread_meshes(const ibm::Domain& dom, const MeshList& list, int nthreads);
  void coupling_buffers();    // marks, velocity cache, force field on huge pages
  uint64_t prepare_spread();  // returns the stamp of the rows to reset
  void reset_spread_rows(int64_t r0, int64_t r1, uint64_t old);
  int64_t fluid_step_coupled(const ibm::Domain& dom, const MeshList& list, int nthreads, double& spread_seconds,
                             double& interp_seconds, double& wait_seconds);
  double interpolate_meshes(const ibm::Domain& dom, const MeshList& list, int nthreads);
  void viscous_update(int32_t id, Mesh& m) const;
  void check_length(const char* what, int64_t len, int64_t expected) const;
  ibm::Domain domain() const;
  int64_t first_outside(const double* x, int64_t n, int* face) const;
  int64_t first_outside(const ibm::Domain& d, const double* x, int64_t n, int* face) const;
  void refuse_meshes_cut_off(const ibm::Domain& d, ibm::Stencil stencil, const char* change) const;
  void refuse_outside(const char* what, int32_t id, const double* x, int64_t n, int32_t status) const;

  fluid::Grid grid_;
  fluid::Relaxation relax_;
  std::array<double, 3> body_{0.0, 0.0, 0.0};
  int threads_ = 0;
  ibm::Stencil stencil_ = ibm::Stencil::Phi2;
  std::unique_ptr<fluid::Fluid<double>> fluid_d_;
  std::unique_ptr<fluid::Fluid<float>> fluid_f_;
  std::vector<double> host_force_;   // host Eulerian force field (AoS), empty = none
  std::vector<double> force_;        // total force field of the last step (AoS), empty = inactive
  std::array<double, 3> last_body_{0.0, 0.0, 0.0};  // body force of the last step
  std::map<int32_t, Mesh> meshes_;
  int32_t next_mesh_id_ = 1;
  int64_t step_ = 0;
  uint64_t generation_ = 1;
  // Multi-rate membranes (LBIB_OPT_MEMBRANE_INTERVAL).
  int64_t membrane_interval_ = 1;
  std::map<int, std::vector<double>> views_;
  // Coupling state: marks of the row blocks spread into (stamp_ of the last step),
  // the velocity on them, and whether force_ is the static field plus the last
  // step's spreading on the marked blocks only (then the next step resets only those).
  std::vector<uint64_t> row_mark_;  // 64-bit stamps: never wrap (2^64 steps)
  std::vector<uint64_t> row_bits_;  // blocks of 2^block_shift_ cells written, per row
  int block_shift_ = 3;
  uint64_t stamp_ = 0;
  std::vector<double> ucache_;
  std::vector<uint8_t> gathered_;  // per mesh of the step: interpolated during the fluid step
  SlabBalance slab_balance_;       // planes per thread of the coupled step (slab_balance.hpp)
  bool force_incremental_ = false;
  // Wall-clock seconds per part of the step, summed over all steps
  // (LBIB_REPORT_TIME_*): step, forces, spreading, fluid, interpolation, guards,
  // waiting halfway through a coupled fluid step.
  std::array<double, 7> time_{};
  bool vtk_float64_ = false;
  bool vtk_compress_ = true;

  // Guards: the state of the last good check, restored on a failure.
  struct Snapshot {
    int64_t step = 0;
    int parity = 0;  // of the AA streaming, see lib/fluid/fluid.hpp
    std::vector<double> pops_d;
    std::vector<float> pops_f;
    std::vector<double> force;
    std::array<double, 3> last_body{};
    // x, v, force, the held model forces (empty unless they stand) and the
    // reaction of massive nodes (empty without mass)
    std::map<int32_t, std::array<std::vector<double>, 5>> meshes;
  };
  void take_snapshot();
  // A change from outside: the guards' copy of the state no longer stands, and a
  // step that fails returns to the state as changed (its copy is taken first).
  void host_changed_state() {
    snapshot_.reset();
    last_good_step_ = step_;
  }
  [[noreturn]] void unstable(const std::string& what);
  std::string check_guards() const;
  GuardLimits guard_;
  std::unique_ptr<Snapshot> snapshot_;
  int64_t last_good_step_ = 0;
  double max_node_speed_ = 0.0;
  double mass0_ = -1.0;
};

}  // namespace lbib::sim
