#include "report.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace lbib_cli {

namespace {

const char* const kAxis[3] = {"x", "y", "z"};
const char* const kCollision[3] = {"BGK", "TRT", "MRT"};
const char* const kModel[4] = {"none", "tether", "skalak", "neo_hookean"};

bool walled(const Scene& sc, int a) {
  return sc.faces[std::size_t(2 * a)].kind != LBIB_BC_PERIODIC;
}

double norm3(const double v[3]) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

}  // namespace

FlowEstimate estimate_flow(const Scene& sc, lbib_sim* sim) {
  FlowEstimate e;
  lbib_sim_get_real(sim, LBIB_OPT_TAU, &e.tau);
  e.nu = (e.tau - 0.5) / 3;
  for (int a = 0; a < 3; ++a) {
    if (!walled(sc, a)) continue;
    const auto& lo = sc.faces[std::size_t(2 * a)];
    const auto& hi = sc.faces[std::size_t(2 * a + 1)];
    e.u_wall = std::max({e.u_wall, norm3(lo.velocity.data()), norm3(hi.velocity.data())});
    double d[3];
    for (int k = 0; k < 3; ++k) d[k] = hi.velocity[std::size_t(k)] - lo.velocity[std::size_t(k)];
    const double rate = norm3(d) / double(sc.size[std::size_t(a)]);
    if (rate > 0 && (!e.shear_rate || rate > *e.shear_rate)) {
      e.shear_rate = rate;
      e.shear_axis = a;
    }
  }
  if (sc.body_force) {
    int walls = 0;
    for (int a = 0; a < 3; ++a) {
      if (!walled(sc, a)) continue;
      ++walls;
      double g[3] = {(*sc.body_force)[0], (*sc.body_force)[1], (*sc.body_force)[2]};
      g[a] = 0;  // the part across the channel drives no flow
      const double n = double(sc.size[std::size_t(a)]);
      const double u = norm3(g) * n * n / (8 * e.nu);  // slit Poiseuille, rho = 1
      if (u > 0 && (!e.u_channel || u < *e.u_channel)) {
        e.u_channel = u;
        e.channel_axis = a;
      }
    }
    e.channel_bound = walls > 1;
  }
  if (e.u_wall > 0 || e.u_channel) e.u_max = e.u_wall + e.u_channel.value_or(0.0);
  return e;
}

std::string describe(const Scene& sc, const Built& b, lbib_sim* sim, int64_t start_step,
                     int64_t steps) {
  std::ostringstream o;
  const int64_t cells = sc.size[0] * sc.size[1] * sc.size[2];
  o << "lbib: scene " << sc.name << " (" << sc.source << ")";
  if (!sc.description.empty()) o << ": " << sc.description;
  o << "\n";
  o << "  domain   " << sc.size[0] << " x " << sc.size[1] << " x " << sc.size[2] << " = " << cells
    << " nodes; steps " << start_step << " -> " << steps << "\n";

  int64_t collision = 1, precision = 0, stencil = 2, threads = 0, balance = 1;
  double magic = 0;
  lbib_sim_get_int(sim, LBIB_OPT_COLLISION, &collision);
  lbib_sim_get_int(sim, LBIB_OPT_PRECISION, &precision);
  lbib_sim_get_int(sim, LBIB_OPT_STENCIL, &stencil);
  lbib_sim_get_int(sim, LBIB_OPT_NUM_THREADS, &threads);
  lbib_sim_get_int(sim, LBIB_OPT_SLAB_BALANCE, &balance);
  lbib_sim_get_real(sim, LBIB_OPT_TRT_MAGIC, &magic);
  const FlowEstimate e = estimate_flow(sc, sim);
  o << "  fluid    " << (collision >= 0 && collision < 3 ? kCollision[collision] : "?") << ", tau "
    << num(e.tau) << " (nu " << num(e.nu) << ")";
  if (collision == LBIB_COLLISION_TRT) o << ", magic " << num(magic);
  o << ", " << (precision == LBIB_PRECISION_FLOAT ? "float" : "double") << " populations";
  if (threads > 0) o << ", " << threads << (threads == 1 ? " thread" : " threads");
  if (balance == 0) o << ", even split of the planes";
  double kT = 0;
  int64_t seed = 0;
  lbib_sim_get_real(sim, LBIB_OPT_TEMPERATURE, &kT);
  lbib_sim_get_int(sim, LBIB_OPT_SEED, &seed);
  if (kT > 0) o << ", thermal kT " << num(kT) << " (seed " << seed << ")";
  o << "\n";

  std::string walls;
  for (int a = 0; a < 3; ++a) {
    for (int s = 0; s < 2; ++s) {
      const auto& f = sc.faces[std::size_t(2 * a + s)];
      if (f.kind == LBIB_BC_PERIODIC) continue;
      walls += std::string(walls.empty() ? "" : ", ") + kFaceNames[2 * a + s] +
               (f.kind == LBIB_BC_WALL ? " wall" : " moving " + vec(f.velocity.data()));
    }
  }
  o << "  bounds   " << (walls.empty() ? std::string("periodic") : walls + ", others periodic")
    << "\n";
  if (sc.body_force) o << "  force    body force " << vec(sc.body_force->data()) << "\n";

  for (const auto& m : b.meshes) {
    int64_t nv = 0, nt = 0, model = 0;
    lbib_mesh_get_size(sim, m.id, &nv, &nt);
    lbib_mesh_get_int(sim, m.id, LBIB_MESH_MODEL, &model);
    o << "  " << m.key << "  id " << m.id << ", " << m.kind << " of " << nv << " vertices, " << nt
      << " triangles at " << vec(m.centre.data(), 4) << ", bounding radius "
      << num(m.bound_radius, 4) << ", model " << (model >= 0 && model < 4 ? kModel[model] : "?");
    double v = 0;
    if (nt > 0 && lbib_mesh_get_real(sim, m.id, LBIB_MESH_VOLUME, &v) == LBIB_OK)
      o << ", volume " << num(v, 5);
    if (nt > 0 && lbib_mesh_get_real(sim, m.id, LBIB_MESH_EDGE_MEAN, &v) == LBIB_OK)
      o << ", mean edge " << num(v, 3);
    o << "\n";
  }
  if (!b.meshes.empty()) {
    int64_t st = 0;
    lbib_sim_get_int(sim, LBIB_OPT_STENCIL, &st);
    const char* names[] = {"?", "?", "phi2", "phi3", "phi4", "phi4c"};
    o << "  ibm      stencil " << (st >= 2 && st <= 5 ? names[st] : "?") << "\n";
  }

  // Dimensionless numbers: they need no units.
  std::string flow;
  if (e.shear_rate) {
    const double h = double(sc.size[std::size_t(e.shear_axis)]);
    flow += "shear rate " + num(*e.shear_rate) + " across " + kAxis[e.shear_axis] +
            ", Re = shear*H^2/nu = " + num(*e.shear_rate * h * h / e.nu, 3);
  }
  if (e.u_channel) {
    const double h = double(sc.size[std::size_t(e.channel_axis)]);
    flow += std::string(flow.empty() ? "" : "; ") + "Poiseuille u_max " +
            (e.channel_bound ? "<= " : "") + num(*e.u_channel, 4) + " across " +
            kAxis[e.channel_axis] + ", Re = u_max*H/nu = " + num(*e.u_channel * h / e.nu, 3);
  }
  if (!flow.empty()) o << "  flow     " << flow << "\n";
  if (e.u_max) {
    o << "  Mach     u_max*sqrt(3) = " << num(*e.u_max * std::sqrt(3.0), 3)
      << " (a priori; the summary gives the measured one)";
    if (*e.u_max * std::sqrt(3.0) > 0.3) o << "  WARNING: above 0.3, compressibility errors grow";
    o << "\n";
  } else if (sc.body_force) {
    o << "  Mach     not known before the run (a body force not along a channel between walls); "
         "the summary gives the measured one\n";
  }
  for (const auto& m : b.meshes) {
    if (!e.shear_rate || m.radius <= 0) continue;
    std::string line = "  " + m.key + "  particle Re = shear*a^2/nu = " +
                       num(*e.shear_rate * m.radius * m.radius / e.nu, 3);
    if ((m.model == LBIB_MODEL_SKALAK || m.model == LBIB_MODEL_NEO_HOOKEAN) && m.ks > 0)
      line += ", Ca = rho*nu*shear*a/ks = " + num(e.nu * *e.shear_rate * m.radius / m.ks, 3);
    o << line << " (a = " << num(m.radius, 4) << ")\n";
  }

  if (sc.dx && sc.dt && sc.rho) {
    const double dx = *sc.dx, dt = *sc.dt, rho = *sc.rho;
    o << "  units    dx " << num(dx) << " m, dt " << num(dt) << " s, rho " << num(rho)
      << " kg/m^3 (lattice -> physical)\n";
    auto row = [&](const std::string& what, double lat, double factor, const char* unit) {
      o << "    " << what << std::string(what.size() < 22 ? 22 - what.size() : 1, ' ') << num(lat)
        << " -> " << num(lat * factor) << " " << unit << "\n";
    };
    for (int a = 0; a < 3; ++a)
      row(std::string("length ") + kAxis[a], double(sc.size[std::size_t(a)]), dx, "m");
    row("viscosity", e.nu, dx * dx / dt, "m^2/s");
    row("simulated time", double(steps - start_step), dt, "s");
    if (e.u_wall > 0) row("wall speed", e.u_wall, dx / dt, "m/s");
    if (e.shear_rate) row("shear rate", *e.shear_rate, 1 / dt, "1/s");
    if (e.u_max) row("u_max (estimate)", *e.u_max, dx / dt, "m/s");
    if (sc.body_force)
      row("body force density", norm3(sc.body_force->data()), rho * dx / (dt * dt), "N/m^3");
    if (sc.temperature && *sc.temperature > 0)  // an energy: rho dx^3 (dx/dt)^2
      row("kT", *sc.temperature, rho * std::pow(dx, 5) / (dt * dt), "J");
    for (std::size_t i = 0; i < sc.meshes.size(); ++i) {
      const auto& ms = sc.meshes[i];
      const auto& mi = b.meshes[i];
      row(ms.key + " radius", mi.radius, dx, "m");
      for (const auto& [k, v] : ms.moduli) {
        // Dimensions: ks, kalpha, ka, k_tether are force/length; kb an energy; kv energy/volume.
        double f = rho * dx * dx * dx / (dt * dt);
        const char* u = "N/m";
        if (k == "kb") {
          f = rho * std::pow(dx, 5) / (dt * dt);
          u = "J";
        } else if (k == "kv") {
          f = rho * dx * dx / (dt * dt);
          u = "Pa";
        }
        row(ms.key + " " + k, v, f, u);
      }
      // Viscous coupling: a friction is a force per velocity, a mass a mass.
      if (ms.friction) row(ms.key + " friction", *ms.friction, rho * dx * dx * dx / dt, "kg/s");
      if (ms.node_mass) row(ms.key + " node_mass", *ms.node_mass, rho * dx * dx * dx, "kg");
      if (ms.velocity) {
        const double speed = std::sqrt((*ms.velocity)[0] * (*ms.velocity)[0] + (*ms.velocity)[1] * (*ms.velocity)[1] +
                                       (*ms.velocity)[2] * (*ms.velocity)[2]);
        row(ms.key + " |velocity|", speed, dx / dt, "m/s");
      }
    }
  }
  return o.str();
}

}  // namespace lbib_cli
