#include "run.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include "build.hpp"
#include "report.hpp"

namespace fs = std::filesystem;

namespace lbib_cli {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// ---- signals: the handler only records the signal; the loop finishes its step.
volatile std::sig_atomic_t g_signal = 0;
// When the first signal came, in ns of CLOCK_MONOTONIC; atomic (lock-free), since the
// handler may run on any of the process's threads, an OpenMP worker included.
std::atomic<int64_t> g_first_signal_ns{0};
static_assert(std::atomic<int64_t>::is_always_lock_free, "an atomic a signal handler may touch");

int64_t monotonic_ns() {
  struct timespec now {};
  clock_gettime(CLOCK_MONOTONIC, &now);  // (async-signal-safe)
  return int64_t(now.tv_sec) * 1000000000 + int64_t(now.tv_nsec);
}

// A second signal a second or more after the first kills at once, as users expect
// of a second Ctrl-C. Sooner it is the same request again: timeout(1) signals the
// child and then its whole process group, and a shell may pass on a Ctrl-C that the
// terminal already sent the group, so one request often arrives twice.
extern "C" void on_signal(int sig) {
  if (!g_signal) {
    g_first_signal_ns.store(monotonic_ns());
    g_signal = sig;
    return;
  }
  if (monotonic_ns() - g_first_signal_ns.load() >= 1000000000) {
    signal(sig, SIG_DFL);
    raise(sig);
  }
}

class SignalGuard {
 public:
  SignalGuard() {
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaddset(&sa.sa_mask, SIGINT);  // (the handler runs for one signal at a time)
    sigaddset(&sa.sa_mask, SIGTERM);
    sa.sa_flags = 0;
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~SignalGuard() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  SignalGuard(const SignalGuard&) = delete;
  SignalGuard& operator=(const SignalGuard&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

// ---- output files -----------------------------------------------------------
std::string padded(int64_t step, int width) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%0*lld", width, static_cast<long long>(step));
  return buf;
}

std::string xml_escape(const std::string& s) {
  std::string r;
  for (char c : s) {
    switch (c) {
      case '&':
        r += "&amp;";
        break;
      case '<':
        r += "&lt;";
        break;
      case '>':
        r += "&gt;";
        break;
      case '"':
        r += "&quot;";
        break;
      default:
        r += c;
    }
  }
  return r;
}

// The files lbib_write_vtk(sim, pre) writes: pre.vti and pre_mesh<id>.vtp per mesh.
std::vector<std::string> vtk_files(lbib_sim* sim, const std::string& pre) {
  std::vector<std::string> files = {pre + ".vti"};
  int64_t count = 0;
  check_run(lbib_mesh_count(sim, &count), "lbib_mesh_count");
  std::vector<int32_t> ids(static_cast<std::size_t>(count));
  if (count > 0) check_run(lbib_mesh_get_ids(sim, ids.data(), count), "lbib_mesh_get_ids");
  for (int32_t id : ids) files.push_back(pre + "_mesh" + std::to_string(id) + ".vtp");
  return files;
}

struct PvdEntry {
  int64_t step;
  int part;  // 0: the fluid, then one per mesh file in name order
  std::string file;
};

class Output {
 public:
  Output(const std::string& dir, const std::string& name, int width)
      : dir_(dir), name_(name), width_(width) {}

  std::string prefix(int64_t step) const { return name_ + "_" + padded(step, width_); }
  std::string path(const std::string& file) const { return (fs::path(dir_) / file).string(); }
  std::string pvd_path() const { return path(name_ + ".pvd"); }

  // The files of this scene's series in the folder: <name>_<step>.vti and
  // <name>_<step>_mesh<id>.vtp, any number of digits (a run of 10⁶ steps or more
  // pads its steps wider than an earlier, shorter one), by step and then by the
  // width of the step's digits.
  using Series = std::map<int64_t, std::map<std::size_t, std::vector<std::string>>>;
  Series series_in_folder() const {
    std::error_code ec;
    Series found;
    const std::string head = name_ + "_";
    for (const auto& e : fs::directory_iterator(dir_, ec)) {
      const std::string f = e.path().filename().string();
      if (f.compare(0, head.size(), head) != 0) continue;
      std::size_t i = head.size(), j = i;
      while (j < f.size() && std::isdigit(static_cast<unsigned char>(f[j]))) ++j;
      if (j == i || j - i > 18) continue;
      const std::string rest = f.substr(j);
      std::size_t k = 5;
      if (rest.compare(0, 5, "_mesh") == 0)
        while (k < rest.size() && std::isdigit(static_cast<unsigned char>(rest[k]))) ++k;
      const bool vti = rest == ".vti";
      const bool vtp = k > 5 && rest.substr(k) == ".vtp";
      if (vti || vtp) found[std::stoll(f.substr(i, j - i))][j - i].push_back(f);
    }
    return found;
  }

  // The VTK files of earlier steps already in the folder (a restarted run keeps
  // them in its series).
  void adopt_existing(int64_t up_to_step) {
    for (const auto& [step, by_width] : series_in_folder()) {
      if (step > up_to_step) continue;
      // One width per step (runs of different lengths may both have left a step's
      // files): this run's width if there, else the widest.
      const auto own = by_width.find(std::size_t(width_));
      add_entries(step, own != by_width.end() ? own->second : by_width.rbegin()->second);
    }
  }

  // lbib_write_vtk at this step, then the .pvd rewritten (temp + rename). The
  // files are those the library writes (<prefix>.vti, <prefix>_mesh<id>.vtp for
  // each mesh), not whatever else of that name is in the folder.
  void write_vtk(lbib_sim* sim, int64_t step) {
    const std::string pre = prefix(step);
    check_run(lbib_write_vtk(sim, path(pre).c_str()), "writing " + path(pre) + ".vti");
    const std::vector<std::string> files = vtk_files(sim, pre);
    for (const auto& f : files) note_file(path(f));
    add_entries(step, files);
    write_pvd();
    ++vtk_steps_;
  }

  // A file this run wrote apart from the series (the failed state's).
  void noted(const std::string& p) { note_file(p); }

  std::string write_checkpoint(lbib_sim* sim, const std::string& file) {
    const std::string p = path(file);
    check_run(lbib_checkpoint_save(sim, p.c_str()), "writing the checkpoint " + p);
    note_file(p);
    ++checkpoints_;
    return p;
  }

  std::size_t files() const { return written_.size(); }
  std::uintmax_t bytes_written() const {
    std::uintmax_t n = 0;
    std::error_code ec;
    for (const auto& f : written_) {
      const auto s = fs::file_size(f, ec);
      if (!ec) n += s;
    }
    return n;
  }
  int vtk_steps() const { return vtk_steps_; }
  int checkpoints() const { return checkpoints_; }
  bool has_series() const { return !entries_.empty(); }

 private:
  void note_file(const std::string& p) { written_.insert(p); }

  void add_entries(int64_t step, std::vector<std::string> files) {
    std::sort(files.begin(), files.end(), [](const std::string& a, const std::string& b) {
      const bool va = a.size() > 4 && a.compare(a.size() - 4, 4, ".vti") == 0;
      const bool vb = b.size() > 4 && b.compare(b.size() - 4, 4, ".vti") == 0;
      if (va != vb) return va;                               // the fluid first, as part 0
      if (a.size() != b.size()) return a.size() < b.size();  // _mesh2 before _mesh10
      return a < b;
    });
    entries_.erase(std::remove_if(entries_.begin(), entries_.end(),
                                  [&](const PvdEntry& e) { return e.step == step; }),
                   entries_.end());
    for (std::size_t i = 0; i < files.size(); ++i) entries_.push_back({step, int(i), files[i]});
  }

  void write_pvd() {
    std::ostringstream o;
    o << "<?xml version=\"1.0\"?>\n"
      << "<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n  "
         "<Collection>\n";
    for (const auto& e : entries_)
      o << "    <DataSet timestep=\"" << e.step << "\" part=\"" << e.part << "\" file=\""
        << xml_escape(e.file) << "\"/>\n";
    o << "  </Collection>\n</VTKFile>\n";
    write_file_atomic(pvd_path(), o.str());
    note_file(pvd_path());
  }

  std::string dir_, name_;
  int width_;
  std::vector<PvdEntry> entries_;
  std::set<std::string> written_;
  int vtk_steps_ = 0, checkpoints_ = 0;
};

// ---- what the summary reports -------------------------------------------------
struct Monitor {
  double mass0 = 0;
  double max_mach = 0;
  int64_t max_mach_step = 0;
  std::vector<std::pair<std::string, double>> volume0;  // per mesh key

  static double mass(lbib_sim* sim) {
    const double* d = nullptr;
    int64_t n = 0;
    uint64_t gen = 0;
    check_run(lbib_sim_view_field(sim, LBIB_FIELD_DENSITY, &d, &n, &gen), "viewing the density");
    double m = 0;
    for (int64_t i = 0; i < n; ++i) m += d[i];
    return m;
  }

  void sample_mach(lbib_sim* sim, int64_t step) {
    const double* u = nullptr;
    int64_t n = 0;
    uint64_t gen = 0;
    check_run(lbib_sim_view_field(sim, LBIB_FIELD_VELOCITY, &u, &n, &gen), "viewing the velocity");
    double m2 = 0;
    for (int64_t i = 0; i + 2 < n; i += 3)
      m2 = std::max(m2, u[i] * u[i] + u[i + 1] * u[i + 1] + u[i + 2] * u[i + 2]);
    const double mach = std::sqrt(3 * m2);
    if (mach > max_mach) {
      max_mach = mach;
      max_mach_step = step;
    }
  }

  static bool volume(lbib_sim* sim, int32_t id, double* v) {
    int64_t nt = 0;
    if (lbib_mesh_get_size(sim, id, nullptr, &nt) != LBIB_OK || nt == 0) return false;
    return lbib_mesh_get_real(sim, id, LBIB_MESH_VOLUME, v) == LBIB_OK;
  }
};

// ---- progress ------------------------------------------------------------------
class Progress {
 public:
  enum class Mode { Off, Bar, Lines };

  Progress(Mode mode, std::string name, int64_t start, int64_t total, int64_t cells)
      : mode_(mode), name_(std::move(name)), start_(start), total_(total), cells_(cells) {
    next_line_ = start_ + tenth();
  }

  // The next step at which a plain line is due (every tenth of the run), so that the
  // run loop can stop there; past the end when there are none.
  int64_t next_stop() const { return mode_ == Mode::Lines ? next_line_ : INT64_MAX; }

  // step: completed steps; stepping: seconds spent stepping since the start.
  void update(int64_t step, double stepping, bool force = false) {
    if (mode_ == Mode::Off) return;
    const double now = seconds_since(t0_);
    const double rate = stepping > 0 ? double(step - start_) / stepping : 0;
    const double eta = rate > 0 ? double(total_ - step) / rate : NAN;
    const double mlups = rate * double(cells_) * 1e-6;
    const double pct =
        total_ > start_ ? 100.0 * double(step - start_) / double(total_ - start_) : 100.0;
    char nums[160];
    std::snprintf(nums, sizeof nums, "%.0f steps/s  %.1f MLUPS  ETA %s", rate, mlups,
                  duration(eta).c_str());
    if (mode_ == Mode::Bar) {
      if (!force && now - last_draw_ < 0.5) return;
      last_draw_ = now;
      int cols = 80;
      struct winsize ws {};
      if (ioctl(STDERR_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 20) cols = ws.ws_col;
      char head[96];
      std::snprintf(head, sizeof head, "%s step %lld/%lld ", name_.c_str(),
                    static_cast<long long>(step), static_cast<long long>(total_));
      const std::string tail = "  " + std::to_string(int(pct)) + "%  " + nums;
      int width = cols - 1 - int(std::string(head).size() + tail.size()) - 2;
      std::string bar;
      if (width >= 10) {
        width = std::min(width, 40);
        const int fill = int(std::floor(pct / 100.0 * width));
        bar = "[" + std::string(std::size_t(fill), '#') +
              std::string(std::size_t(width - fill), '.') + "]";
      }
      std::fprintf(stderr, "\r%s%s%s\x1b[K", head, bar.c_str(), tail.c_str());
      std::fflush(stderr);
      drawn_ = true;
    } else {
      if (!force && step < next_line_) return;
      while (next_line_ <= step) next_line_ += tenth();
      std::fprintf(stderr, "lbib: %s: step %lld/%lld (%.0f%%), %s\n", name_.c_str(),
                   static_cast<long long>(step), static_cast<long long>(total_), pct, nums);
      std::fflush(stderr);
    }
  }

  void finish() {
    if (mode_ == Mode::Bar && drawn_) {
      std::fprintf(stderr, "\n");
      std::fflush(stderr);
    }
  }

 private:
  int64_t tenth() const { return std::max<int64_t>(1, (total_ - start_ + 9) / 10); }

  Mode mode_;
  std::string name_;
  int64_t start_, total_, cells_;
  Clock::time_point t0_ = Clock::now();
  double last_draw_ = -1;
  int64_t next_line_;
  bool drawn_ = false;
};

// ---- restart -----------------------------------------------------------------------
SimPtr load_checkpoint(const Scene& sc, const Built& fresh, const std::string& file) {
  lbib_sim* raw = nullptr;
  const int32_t st = lbib_checkpoint_load(&raw, file.c_str());
  if (st != LBIB_OK) throw InputError(file + ": cannot restart from it: " + library_says(st));
  SimPtr sim(raw);
  auto refuse = [&](const std::string& what) {
    throw InputError(file + ": this checkpoint is not one of " + sc.source + ": " + what);
  };
  int64_t n[3] = {0, 0, 0};
  check_run(lbib_sim_get_size(raw, &n[0], &n[1], &n[2]), "lbib_sim_get_size");
  if (n[0] != sc.size[0] || n[1] != sc.size[1] || n[2] != sc.size[2])
    refuse("its domain is " + std::to_string(n[0]) + " x " + std::to_string(n[1]) + " x " +
           std::to_string(n[2]) + ", the scene's " + std::to_string(sc.size[0]) + " x " +
           std::to_string(sc.size[1]) + " x " + std::to_string(sc.size[2]));
  double tau_c = 0, tau_s = 0;
  lbib_sim_get_real(raw, LBIB_OPT_TAU, &tau_c);
  lbib_sim_get_real(fresh.sim.get(), LBIB_OPT_TAU, &tau_s);
  if (tau_c != tau_s) refuse("its tau is " + num(tau_c, 17) + ", the scene's " + num(tau_s, 17));
  for (int32_t key :
       {int32_t(LBIB_OPT_COLLISION), int32_t(LBIB_OPT_PRECISION), int32_t(LBIB_OPT_STENCIL)}) {
    int64_t a = 0, b = 0;
    lbib_sim_get_int(raw, key, &a);
    lbib_sim_get_int(fresh.sim.get(), key, &b);
    const char* what = key == LBIB_OPT_COLLISION   ? "collision"
                       : key == LBIB_OPT_PRECISION ? "precision"
                                                   : "stencil";
    if (a != b)
      refuse(std::string("its ") + what + " is " + std::to_string(a) + ", the scene's " +
             std::to_string(b));
  }
  // The rest of the physics: a checkpoint carries its own, and a restart continues
  // it, so a scene that says otherwise is refused rather than silently overruled.
  lbib_sim* const sc_sim = fresh.sim.get();
  auto same_real = [&](lbib_sim* a, lbib_sim* b, auto get, int32_t key, const std::string& what) {
    double x = 0, y = 0;
    get(a, key, &x);
    get(b, key, &y);
    if (!(x == y || (std::isnan(x) && std::isnan(y))))
      refuse("its " + what + " is " + num(x, 17) + ", the scene's " + num(y, 17));
  };
  auto same_int = [&](lbib_sim* a, lbib_sim* b, auto get, int32_t key, const std::string& what) {
    int64_t x = 0, y = 0;  // (as integers: a seed of 2^62 + 1 is not 2^62)
    get(a, key, &x);
    get(b, key, &y);
    if (x != y) refuse("its " + what + " is " + std::to_string(x) + ", the scene's " + std::to_string(y));
  };
  auto sim_real = [](lbib_sim* q, int32_t key, double* v) { lbib_sim_get_real(q, key, v); };
  auto sim_int = [](lbib_sim* q, int32_t key, int64_t* v) { lbib_sim_get_int(q, key, v); };
  int64_t collision = 0;
  lbib_sim_get_int(raw, LBIB_OPT_COLLISION, &collision);
  if (collision == LBIB_COLLISION_TRT) same_real(raw, sc_sim, sim_real, LBIB_OPT_TRT_MAGIC, "fluid.trt_magic");
  same_real(raw, sc_sim, sim_real, LBIB_OPT_TEMPERATURE, "fluid.temperature");
  same_int(raw, sc_sim, sim_int, LBIB_OPT_SEED, "fluid.seed");
  same_int(raw, sc_sim, sim_int, LBIB_OPT_MEMBRANE_INTERVAL, "ibm.membrane_interval");
  double g_c[3] = {0, 0, 0}, g_s[3] = {0, 0, 0};
  lbib_sim_get_vec3(raw, LBIB_OPT_BODY_FORCE, g_c);
  lbib_sim_get_vec3(sc_sim, LBIB_OPT_BODY_FORCE, g_s);
  if (g_c[0] != g_s[0] || g_c[1] != g_s[1] || g_c[2] != g_s[2])
    refuse("its forces.body_force is " + vec(g_c, 17) + ", the scene's " + vec(g_s, 17));
  static const char* const kFace[6] = {"xmin", "xmax", "ymin", "ymax", "zmin", "zmax"};
  for (int32_t f = 0; f < 6; ++f) {
    int32_t kc = 0, ks = 0;
    double uc[3] = {0, 0, 0}, us[3] = {0, 0, 0};
    lbib_sim_get_boundary(raw, f, &kc, uc);
    lbib_sim_get_boundary(sc_sim, f, &ks, us);
    static const char* const kKind[3] = {"periodic", "wall", "moving wall"};
    if (kc != ks)
      refuse(std::string("its face ") + kFace[f] + " is " + kKind[kc] + ", the scene's " + kKind[ks]);
    if (uc[0] != us[0] || uc[1] != us[1] || uc[2] != us[2])
      refuse(std::string("its wall ") + kFace[f] + " moves at " + vec(uc, 17) + ", the scene's at " + vec(us, 17));
  }
  int64_t count = 0;
  check_run(lbib_mesh_count(raw, &count), "lbib_mesh_count");
  if (count != int64_t(fresh.meshes.size()))
    refuse("it has " + std::to_string(count) + " meshes, the scene " +
           std::to_string(fresh.meshes.size()));
  std::vector<int32_t> ids(static_cast<std::size_t>(count));
  check_run(lbib_mesh_get_ids(raw, ids.data(), count), "lbib_mesh_get_ids");
  for (std::size_t i = 0; i < ids.size(); ++i) {
    int64_t va = 0, vb = 0, ta = 0, tb = 0;
    lbib_mesh_get_size(raw, ids[i], &va, &ta);
    lbib_mesh_get_size(fresh.sim.get(), fresh.meshes[i].id, &vb, &tb);
    if (ids[i] != fresh.meshes[i].id || va != vb || ta != tb)
      refuse("its mesh " + std::to_string(ids[i]) + " (" + std::to_string(va) +
             " vertices) is not " + fresh.meshes[i].key + " (id " +
             std::to_string(fresh.meshes[i].id) + ", " + std::to_string(vb) + " vertices)");
    const std::string& key = fresh.meshes[i].key;
    const int32_t id = ids[i];
    auto mesh_real = [id](lbib_sim* q, int32_t k, double* v) { lbib_mesh_get_real(q, id, k, v); };
    auto mesh_int = [id](lbib_sim* q, int32_t k, int64_t* v) { lbib_mesh_get_int(q, id, k, v); };
    same_int(raw, sc_sim, mesh_int, LBIB_MESH_MODEL, key + ".model (as lbib_model)");
    const std::pair<int32_t, const char*> keys[] = {
        {LBIB_MESH_KS, "ks"}, {LBIB_MESH_KALPHA, "kalpha"},   {LBIB_MESH_KB, "kb"},
        {LBIB_MESH_KV, "kv"}, {LBIB_MESH_KA, "ka"},           {LBIB_MESH_K_TETHER, "k_tether"},
        {LBIB_MESH_FRICTION, "friction"}, {LBIB_MESH_NODE_MASS, "node_mass"}};
    for (const auto& [k, name] : keys) same_real(raw, sc_sim, mesh_real, k, key + "." + name);
  }
  return sim;
}

}  // namespace

int run_scene(const Scene& scene, const RunOptions& opt) {
  const Scene& sc = scene;
  const int64_t steps = opt.steps.value_or(sc.steps);
  const int64_t vtk_every = opt.vtk_every.value_or(sc.vtk_every);
  const int64_t chk_every = opt.checkpoint_every.value_or(sc.checkpoint_every);

  // Everything is checked before anything is written.
  Overrides ov;
  ov.threads = opt.threads;
  Built b = build_scene(sc, ov);
  if (!opt.restart.empty()) {
    SimPtr loaded = load_checkpoint(sc, b, opt.restart);
    // Output options, threads and the split of the planes are not physics (nor
    // saved): this run's scene and flags set them.
    apply_output_options(sc, loaded.get());
    if (opt.threads)
      check_run(lbib_sim_set_int(loaded.get(), LBIB_OPT_NUM_THREADS, *opt.threads), "--threads");
    else if (sc.threads)
      check_run(lbib_sim_set_int(loaded.get(), LBIB_OPT_NUM_THREADS, *sc.threads), "fluid.threads");
    if (sc.slab_balance)
      check_run(lbib_sim_set_int(loaded.get(), LBIB_OPT_SLAB_BALANCE, *sc.slab_balance ? 1 : 0), "ibm.slab_balance");
    b.sim = std::move(loaded);
  }
  lbib_sim* sim = b.sim.get();
  int64_t step = 0;
  check_run(lbib_sim_get_step(sim, &step), "lbib_sim_get_step");
  const int64_t start = step;
  if (start > steps)
    throw InputError(opt.restart + ": the checkpoint is at step " + std::to_string(start) +
                     ", beyond the " + std::to_string(steps) + " steps of the run (" +
                     (opt.steps ? "--steps" : sc.where("run.steps")) + "); give a larger --steps");

  if (!opt.quiet) {
    std::fputs(describe(sc, b, sim, start, steps).c_str(), stdout);
    std::fflush(stdout);
  }
  if (opt.dry_run) {
    if (!opt.quiet)
      std::printf("lbib: %s: the scene is valid (dry run: nothing run, nothing written)\n",
                  sc.name.c_str());
    return kExitOk;
  }

  // Only now does anything touch the disk.
  std::error_code ec;
  fs::create_directories(opt.out_dir, ec);
  if (ec) throw RunError(opt.out_dir + ": cannot create the output folder: " + ec.message());
  int width = 6;
  for (int64_t s = steps; s >= 1000000; s /= 10) ++width;
  // A folder the run cannot write to is found now, not after the steps.
  // (O_EXCL: a file of that name, however unlikely, is never truncated.)
  for (int k = 0;; ++k) {
    const std::string probe =
        (fs::path(opt.out_dir) / (".lbib-probe-" + std::to_string(getpid()) + "-" + std::to_string(k))).string();
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
    if (fd >= 0) {
      ::close(fd);
      std::remove(probe.c_str());
      break;
    }
    if (errno != EEXIST || k == 99)
      throw RunError(opt.out_dir + ": cannot write into the output folder: " + std::strerror(errno));
  }
  Output out(opt.out_dir, sc.name, width);
  if (start > 0 && vtk_every > 0) out.adopt_existing(start);
  if (start == 0 && vtk_every > 0 && !opt.quiet) {
    // Files of an earlier run of this name stay (nothing a user wrote is deleted),
    // but this run's series will not list those it does not rewrite: say so.
    std::size_t n = 0;
    std::string first;
    for (const auto& [st, by_width] : out.series_in_folder()) {
      std::set<std::string> own;
      if (st <= steps && (st % vtk_every == 0 || st == steps))
        for (const auto& f : vtk_files(sim, out.prefix(st))) own.insert(f);
      for (const auto& [w, files] : by_width)
        for (const auto& f : files)
          if (!own.count(f)) {
            ++n;
            if (first.empty()) first = f;
          }
    }
    if (n > 0)
      std::fprintf(stderr,
                   "lbib: %s: note: %s already holds %zu VTK file%s of a run named \"%s\" that this run "
                   "does not rewrite (%s, ...); they stay, and its %s.pvd lists only the files it writes\n",
                   sc.name.c_str(), opt.out_dir.c_str(), n, n == 1 ? "" : "s", sc.name.c_str(), first.c_str(),
                   sc.name.c_str());
  }

  Monitor mon;
  mon.mass0 = Monitor::mass(sim);
  mon.sample_mach(sim, start);
  for (const auto& m : b.meshes) {
    double v = 0;
    if (Monitor::volume(sim, m.id, &v)) mon.volume0.emplace_back(m.key, v);
  }

  const int64_t cells = sc.size[0] * sc.size[1] * sc.size[2];
  const Progress::Mode mode =
      opt.quiet ? Progress::Mode::Off
                : (isatty(STDERR_FILENO) ? Progress::Mode::Bar : Progress::Mode::Lines);
  Progress progress(mode, sc.name, start, steps, cells);

  g_signal = 0;
  SignalGuard guard;
  const auto t0 = Clock::now();
  double stepping = 0;
  if (vtk_every > 0 && start == 0) out.write_vtk(sim, 0);
  // A run of 0 steps still ends with its last-step checkpoint (step 0).
  if (chk_every > 0 && start == 0 && steps == 0) out.write_checkpoint(sim, out.prefix(0) + ".lbchk");

  std::string failure;
  int64_t chunk = 1;
  auto last_sample = Clock::now();
  while (step < steps && !g_signal) {
    int64_t next = steps;
    if (vtk_every > 0) next = std::min(next, (step / vtk_every + 1) * vtk_every);
    if (chk_every > 0) next = std::min(next, (step / chk_every + 1) * chk_every);
    next = std::min(next, progress.next_stop());
    const int64_t n = std::min(chunk, next - step);
    const auto ts = Clock::now();
    const int32_t st = lbib_sim_step(sim, n);
    const double dt = seconds_since(ts);
    if (st != LBIB_OK) {
      failure = library_says(st);
      lbib_sim_get_step(sim, &step);
      break;
    }
    stepping += dt;
    step += n;
    // Chunks of about 0.1 s: the progress bar stays live and a signal is seen soon.
    chunk = std::max<int64_t>(1, int64_t(0.1 * double(n) / std::max(dt, 1e-9)));
    chunk = std::min<int64_t>(chunk, 2 * n + 1);

    const bool vtk_now = vtk_every > 0 && (step % vtk_every == 0 || step == steps);
    const bool chk_now = chk_every > 0 && (step % chk_every == 0 || step == steps);
    if (vtk_now || chk_now || seconds_since(last_sample) > 0.5 || step == steps) {
      mon.sample_mach(sim, step);
      last_sample = Clock::now();
    }
    if (vtk_now) out.write_vtk(sim, step);
    if (chk_now) out.write_checkpoint(sim, out.prefix(step) + ".lbchk");
    progress.update(step, stepping, step == steps);
  }
  progress.finish();
  const double wall = seconds_since(t0);

  std::string interrupted_ck;
  const int sig = g_signal;
  if (sig && failure.empty()) {
    interrupted_ck = out.write_checkpoint(sim, sc.name + "_interrupted.lbchk");
  }
  // After a failure the simulation is at its last good state (that of the last
  // passed guard check): written before the summary, which counts it.
  const std::string failed_pre = out.path(sc.name + "_failed");
  const bool failed_written = !failure.empty() && lbib_write_vtk(sim, failed_pre.c_str()) == LBIB_OK;
  if (failed_written)
    for (const auto& f : vtk_files(sim, failed_pre)) out.noted(f);

  // ---- summary
  const int64_t done = step - start;
  const double mlups = stepping > 0 ? double(done) * double(cells) / stepping * 1e-6 : 0;
  double mass_drift = 0;
  bool mass_ok = true;
  if (failure.empty()) {
    mon.sample_mach(sim, step);
    mass_drift = mon.mass0 != 0 ? (Monitor::mass(sim) - mon.mass0) / mon.mass0 : 0;
  } else {
    mass_ok = false;
  }
  std::string line = "lbib: " + sc.name + ": ";
  if (!failure.empty())
    line += "FAILED, back at step " + std::to_string(step) + ", ";
  else if (sig)
    line += std::string("interrupted by ") + (sig == SIGINT ? "SIGINT" : "SIGTERM") + " at step " +
            std::to_string(step) + ", ";
  else
    line += "done, ";
  line += std::to_string(done) + " steps (" + std::to_string(start) + " -> " +
          std::to_string(step) + ") in " + duration(wall) + ", " + num(mlups, 3) + " MLUPS; " +
          std::to_string(out.files()) + " files (" + bytes(out.bytes_written()) + ") in " +
          opt.out_dir;
  if (mass_ok) line += "; mass drift " + num(mass_drift, 3);
  line +=
      "; max Mach " + num(mon.max_mach, 3) + " (step " + std::to_string(mon.max_mach_step) + ")";
  for (const auto& [key, v0] : mon.volume0) {
    const auto it = std::find_if(b.meshes.begin(), b.meshes.end(),
                                 [&](const MeshInfo& m) { return m.key == key; });
    double v = 0;
    if (it != b.meshes.end() && Monitor::volume(sim, it->id, &v) && v0 != 0)
      line += "; " + key + " volume drift " + num((v - v0) / v0, 3);
  }
  std::printf("%s\n", line.c_str());
  if (!opt.quiet) {
    if (out.has_series())
      std::printf("  series      %s (%d steps, open it in ParaView)\n", out.pvd_path().c_str(),
                  out.vtk_steps());
    if (out.checkpoints())
      std::printf("  checkpoints %d in %s\n", out.checkpoints(), opt.out_dir.c_str());
    std::printf("  timing      %s stepping, %s writing and checking\n", duration(stepping).c_str(),
                duration(std::max(0.0, wall - stepping)).c_str());
    // Where the stepping went, by the library's own clocks (LBIB_REPORT_TIME_*).
    double tp[7] = {0, 0, 0, 0, 0, 0, 0};
    for (int k = 0; k < 7; ++k) lbib_sim_get_real(sim, LBIB_REPORT_TIME_STEP + k, &tp[k]);
    if (tp[0] > 0) {
      auto pc = [&](double v) { return num(100.0 * v / tp[0], 2) + " %"; };
      if (b.meshes.empty())  // (the IBM parts are then only the step's own overhead)
        std::printf("  step parts  fluid %s, guards %s, the rest (set-up of each step) %s\n", pc(tp[3]).c_str(),
                    pc(tp[5]).c_str(), pc(std::max(0.0, tp[0] - tp[3] - tp[5])).c_str());
      else
        std::printf("  step parts  fluid %s, node forces %s, spreading %s, interpolation %s, guards %s%s\n",
                    pc(tp[3]).c_str(), pc(tp[1]).c_str(), pc(tp[2]).c_str(), pc(tp[4]).c_str(), pc(tp[5]).c_str(),
                    tp[6] > 0 ? (", threads waiting " + pc(tp[6])).c_str() : "");
    }
    // The library's self-report: how close each method is to where it fails.
    double margin = 0, balance = 0;
    lbib_sim_get_real(sim, LBIB_REPORT_TAU_MARGIN, &margin);
    lbib_sim_get_real(sim, LBIB_REPORT_FORCE_BALANCE, &balance);
    std::printf("  report      tau - 1/2 = %s%s; spreading momentum balance %s\n", num(margin, 3).c_str(),
                margin < 0.01 ? " (close to the BGK stability limit)" : "", num(balance, 2).c_str());
    for (const auto& m : b.meshes) {
      double spacing = 0, area = 0;
      if (lbib_mesh_get_real(sim, m.id, LBIB_MESH_EDGE_MEAN, &spacing) != LBIB_OK) continue;
      lbib_mesh_get_real(sim, m.id, LBIB_MESH_AREA_DRIFT, &area);
      std::printf("  %-11s node spacing %s dx%s, area drift %s\n", m.key.c_str(), num(spacing, 3).c_str(),
                  spacing > 1.0 ? " (coarser than the lattice: the membrane leaks)" : "", num(area, 3).c_str());
    }
  }
  std::fflush(stdout);

  if (!failure.empty()) {
    // The library's message names what tripped and at which step.
    std::fprintf(stderr, "lbib: %s: the run failed: %s\n", sc.name.c_str(), failure.c_str());
    if (failed_written)
      std::fprintf(stderr, "lbib: %s: the last good state (step %lld) is in %s.vti\n",
                   sc.name.c_str(), static_cast<long long>(step), failed_pre.c_str());
    return kExitFailure;
  }
  if (sig) {
    const bool builtin = sc.source.rfind("builtin:", 0) == 0;
    const std::string again = (builtin ? "--scene " + sc.source.substr(8) : sc.source) +
                              (opt.steps ? " --steps " + std::to_string(steps) : "") +
                              (opt.vtk_every ? " --vtk-every " + std::to_string(*opt.vtk_every) : "") +
                              (opt.checkpoint_every ? " --checkpoint-every " + std::to_string(*opt.checkpoint_every)
                                                    : "") +
                              (opt.threads ? " --threads " + std::to_string(*opt.threads) : "") + " --out " +
                              opt.out_dir + " --restart " + interrupted_ck;
    std::fprintf(stderr, "lbib: %s: checkpoint %s; continue with: lbib run %s\n", sc.name.c_str(),
                 interrupted_ck.c_str(), again.c_str());
    return sig == SIGINT ? kExitSigint : kExitSigterm;
  }
  return kExitOk;
}

}  // namespace lbib_cli
