#include "io/vtk.hpp"

#include <zlib.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "error.hpp"
#include "io/atomic_file.hpp"

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "lib/io/vtk.cpp writes byte_order=\"LittleEndian\" by copying host values"
#endif

namespace lbib::io {

namespace {

// VTK's default compression block (vtkXMLWriter::BlockSize); a multiple of 8, so
// no value straddles two blocks.
constexpr std::size_t kBlockSize = 32768;

// C++ leaves a double beyond the float range undefined on conversion; IEEE rounds
// it to ±inf, and so do we, explicitly. 0x1.ffffffp127 = FLT_MAX + half an ulp,
// from where round-to-nearest-even goes to infinity.
float to_float32(double v) {
  if (std::fabs(v) >= 0x1.ffffffp127)
    return v > 0 ? std::numeric_limits<float>::infinity() : -std::numeric_limits<float>::infinity();
  return static_cast<float>(v);
}

// Where an array's values come from and how they are stored.
enum class Kind { Real32, Real64, Int32AsInt64, Sequence64 };

struct Source {
  Kind kind;
  const double* reals = nullptr;  // Real32, Real64
  const int32_t* ints = nullptr;  // Int32AsInt64
  int64_t count = 0;              // number of values (tuples * components)
  int64_t seq_first = 0;          // Sequence64: value i is seq_first + i * seq_step
  int64_t seq_step = 0;
};

std::size_t value_size(Kind k) { return k == Kind::Real32 ? 4 : 8; }

const char* vtk_type(Kind k) {
  switch (k) {
    case Kind::Real32:
      return "Float32";
    case Kind::Real64:
      return "Float64";
    default:
      return "Int64";
  }
}

// Little-endian bytes of values [first, first + n) of `s` into `out`.
void encode(const Source& s, int64_t first, int64_t n, unsigned char* out) {
  switch (s.kind) {
    case Kind::Real32:
      for (int64_t i = 0; i < n; ++i) {
        const float f = to_float32(s.reals[first + i]);
        std::memcpy(out + 4 * i, &f, 4);
      }
      break;
    case Kind::Real64:
      if (n > 0) std::memcpy(out, s.reals + first, static_cast<std::size_t>(n) * 8);
      break;
    case Kind::Int32AsInt64:
      for (int64_t i = 0; i < n; ++i) {
        const int64_t v = s.ints[first + i];
        std::memcpy(out + 8 * i, &v, 8);
      }
      break;
    case Kind::Sequence64:
      for (int64_t i = 0; i < n; ++i) {
        const int64_t v = s.seq_first + (first + i) * s.seq_step;
        std::memcpy(out + 8 * i, &v, 8);
      }
      break;
  }
}

std::string xml_escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// XML 1.0 allows no control characters but tab, CR and LF, and attribute values
// normalise those to spaces: refuse them all.
bool has_control_chars(const std::string& s) {
  for (const char c : s)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return true;
  return false;
}

// The <AppendedData> section: arrays in the order their <DataArray> elements
// appear, each encoded (and compressed) when added, so that its offset is known.
class Appended {
 public:
  explicit Appended(const VtkOptions& o) : compress_(o.compress), level_(o.level) {}

  // Encodes an array and returns its <DataArray .../> element.
  std::string add(const std::string& name, int components, const Source& src,
                  const std::string& extra_attrs = "") {
    Entry e;
    e.src = src;
    const std::size_t vsize = value_size(src.kind);
    const uint64_t nbytes = static_cast<uint64_t>(src.count) * vsize;
    if (compress_) {
      const uint64_t nblocks = (nbytes + kBlockSize - 1) / kBlockSize;
      e.header = {nblocks, kBlockSize, nbytes % kBlockSize};
      const int64_t per_block = static_cast<int64_t>(kBlockSize / vsize);
      std::vector<unsigned char> raw(kBlockSize);
      std::vector<unsigned char> packed(compressBound(kBlockSize));
      for (uint64_t b = 0; b < nblocks; ++b) {
        const int64_t first = static_cast<int64_t>(b) * per_block;
        const int64_t n = std::min(per_block, src.count - first);
        encode(src, first, n, raw.data());
        uLongf csize = static_cast<uLongf>(packed.size());
        const int rc = compress2(packed.data(), &csize, raw.data(),
                                 static_cast<uLong>(static_cast<std::size_t>(n) * vsize), level_);
        if (rc != Z_OK)
          fail(rc == Z_MEM_ERROR ? LBIB_ENOMEM : LBIB_EINTERNAL, "zlib compress2 failed (", rc,
               ") on array '", name, "'");
        e.header.push_back(csize);
        e.packed.append(reinterpret_cast<const char*>(packed.data()), csize);
      }
      e.size = 8 * e.header.size() + e.packed.size();
    } else {
      e.header = {nbytes};
      e.size = 8 + nbytes;
    }
    std::string xml = std::string("<DataArray type=\"") + vtk_type(src.kind) + "\" Name=\"" +
                      xml_escape(name) + "\"";
    if (components != 1) xml += " NumberOfComponents=\"" + std::to_string(components) + "\"";
    xml += extra_attrs + " format=\"appended\" offset=\"" + std::to_string(total_) + "\"/>\n";
    total_ += e.size;
    entries_.push_back(std::move(e));
    return xml;
  }

  void write_to(AtomicFile& f) const {
    std::vector<unsigned char> buf;
    for (const Entry& e : entries_) {
      f.write(e.header.data(), e.header.size() * sizeof(uint64_t));
      if (compress_) {
        f.write(e.packed);
      } else if (e.src.kind == Kind::Real64) {
        f.write(e.src.reals, static_cast<std::size_t>(e.src.count) * 8);
      } else {
        const int64_t chunk = 1 << 17;
        buf.resize(static_cast<std::size_t>(chunk) * 8);
        for (int64_t first = 0; first < e.src.count; first += chunk) {
          const int64_t n = std::min(chunk, e.src.count - first);
          encode(e.src, first, n, buf.data());
          f.write(buf.data(), static_cast<std::size_t>(n) * value_size(e.src.kind));
        }
      }
    }
  }

 private:
  struct Entry {
    Source src;
    std::vector<uint64_t> header;
    std::string packed;  // compressed blocks, back to back
    uint64_t size = 0;   // bytes in the appended section, header included
  };
  bool compress_;
  int level_;
  std::vector<Entry> entries_;
  uint64_t total_ = 0;
};

void check_options(const char* fn, const std::string& path, const VtkOptions& o) {
  if (o.precision != Precision::Float32 && o.precision != Precision::Float64)
    fail(LBIB_EINVAL, fn, " ", path, ": unknown precision ", static_cast<int>(o.precision));
  if (o.level < -1 || o.level > 9)
    fail(LBIB_EINVAL, fn, " ", path, ": zlib level ", o.level, " is not in [-1, 9]");
}

// Checks a list of arrays that must each have `expected` tuples.
void check_arrays(const char* fn, const std::string& path, const char* where,
                  const std::vector<DataArray>& arrays, int64_t expected, const char* what) {
  std::set<std::string> names;
  for (const DataArray& a : arrays) {
    if (a.name.empty()) fail(LBIB_EINVAL, fn, " ", path, ": a ", where, " array has an empty name");
    if (has_control_chars(a.name))
      fail(LBIB_EINVAL, fn, " ", path, ": ", where, " array name '", a.name,
           "' contains control characters");
    if (!names.insert(a.name).second)
      fail(LBIB_EINVAL, fn, " ", path, ": two ", where, " arrays are named '", a.name, "'");
    if (a.components < 1)
      fail(LBIB_EINVAL, fn, " ", path, ": ", where, " array '", a.name, "' has ", a.components,
           " components");
    if (a.tuples != expected)
      fail(LBIB_EINVAL, fn, " ", path, ": ", where, " array '", a.name, "' has ", a.tuples,
           " tuples, expected ", expected, " (one per ", what, ")");
    if (expected > std::numeric_limits<int64_t>::max() / 8 / a.components)
      fail(LBIB_ENOMEM, fn, " ", path, ": ", where, " array '", a.name, "' is too large");
    if (a.data == nullptr && expected > 0)
      fail(LBIB_EINVAL, fn, " ", path, ": ", where, " array '", a.name, "' has NULL data");
  }
}

Source reals(const double* data, int64_t count, Precision p) {
  Source s{p == Precision::Float64 ? Kind::Real64 : Kind::Real32};
  s.reals = data;
  s.count = count;
  return s;
}

Source sequence(int64_t count, int64_t first, int64_t step) {
  Source s{Kind::Sequence64};
  s.count = count;
  s.seq_first = first;
  s.seq_step = step;
  return s;
}

// <PointData Scalars=... Vectors=...> or <CellData ...>: the first one-component
// array is the active scalar, the first three-component one the active vector.
std::string attributes_open(const char* tag, const std::vector<DataArray>& arrays) {
  std::string s = std::string("<") + tag;
  for (const DataArray& a : arrays)
    if (a.components == 1) {
      s += " Scalars=\"" + xml_escape(a.name) + "\"";
      break;
    }
  for (const DataArray& a : arrays)
    if (a.components == 3) {
      s += " Vectors=\"" + xml_escape(a.name) + "\"";
      break;
    }
  return s + ">\n";
}

std::string data_section(const char* tag, const std::vector<DataArray>& arrays, Appended& app,
                         Precision p, const char* indent) {
  std::string s = std::string(indent) + attributes_open(tag, arrays);
  for (const DataArray& a : arrays)
    s += std::string(indent) + "  " +
         app.add(a.name, a.components, reals(a.data, a.tuples * a.components, p));
  return s + indent + "</" + tag + ">\n";
}

std::string file_open(const char* type, const VtkOptions& o) {
  std::string s = std::string("<?xml version=\"1.0\"?>\n<VTKFile type=\"") + type +
                  "\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\"";
  if (o.compress) s += " compressor=\"vtkZLibDataCompressor\"";
  return s + ">\n";
}

std::string field_data(Appended& app, const VtkOptions& o, double& time_storage) {
  if (!std::isfinite(o.time)) return "";
  time_storage = o.time;
  Source s{Kind::Real64};
  s.reals = &time_storage;
  s.count = 1;
  return "    <FieldData>\n      " + app.add("TimeValue", 1, s, " NumberOfTuples=\"1\"") +
         "    </FieldData>\n";
}

void write_file(const std::string& path, const std::string& xml, const Appended& app) {
  AtomicFile f(path);
  f.write(xml);
  f.write("  <AppendedData encoding=\"raw\">\n   _");
  app.write_to(f);
  f.write("\n  </AppendedData>\n</VTKFile>\n");
  f.commit();
}

}  // namespace

void write_vti(const std::string& path, const int64_t dims[3],
               const std::vector<DataArray>& point_data, const VtkOptions& options) {
  constexpr const char* fn = "write_vti";
  check_options(fn, path, options);
  if (dims == nullptr) fail(LBIB_EINVAL, fn, " ", path, ": NULL dims");
  int64_t npoints = 1;
  for (int d = 0; d < 3; ++d) {
    if (dims[d] < 1)
      fail(LBIB_EINVAL, fn, " ", path, ": dims[", d, "] = ", dims[d], ", must be at least 1");
    if (dims[d] > std::numeric_limits<int64_t>::max() / 8 / npoints)
      fail(LBIB_ENOMEM, fn, " ", path, ": ", dims[0], "x", dims[1], "x", dims[2],
           " points overflow");
    npoints *= dims[d];
  }
  check_arrays(fn, path, "point data", point_data, npoints, "point");

  const std::string extent = "0 " + std::to_string(dims[0] - 1) + " 0 " +
                             std::to_string(dims[1] - 1) + " 0 " + std::to_string(dims[2] - 1);
  Appended app(options);
  double time = 0;
  std::string xml = file_open("ImageData", options);
  xml += "  <ImageData WholeExtent=\"" + extent + "\" Origin=\"0 0 0\" Spacing=\"1 1 1\">\n";
  xml += field_data(app, options, time);
  xml += "    <Piece Extent=\"" + extent + "\">\n";
  xml += data_section("PointData", point_data, app, options.precision, "      ");
  xml += "      <CellData>\n      </CellData>\n";
  xml += "    </Piece>\n  </ImageData>\n";
  write_file(path, xml, app);
}

void write_vtp(const std::string& path, const double* xyz, int64_t npoints, const int32_t* tris,
               int64_t ntris, const std::vector<DataArray>& point_data,
               const std::vector<DataArray>& cell_data, const VtkOptions& options) {
  constexpr const char* fn = "write_vtp";
  check_options(fn, path, options);
  if (npoints < 0) fail(LBIB_EINVAL, fn, " ", path, ": npoints = ", npoints);
  if (ntris < 0) fail(LBIB_EINVAL, fn, " ", path, ": ntris = ", ntris);
  if (npoints > std::numeric_limits<int64_t>::max() / 24 ||
      ntris > std::numeric_limits<int64_t>::max() / 24)
    fail(LBIB_ENOMEM, fn, " ", path, ": ", npoints, " points, ", ntris, " triangles overflow");
  if (xyz == nullptr && npoints > 0) fail(LBIB_EINVAL, fn, " ", path, ": NULL xyz");
  if (tris == nullptr && ntris > 0) fail(LBIB_EINVAL, fn, " ", path, ": NULL tris");
  for (int64_t t = 0; t < ntris; ++t)
    for (int c = 0; c < 3; ++c) {
      const int32_t v = tris[3 * t + c];
      if (v < 0 || v >= npoints)
        fail(LBIB_EINVAL, fn, " ", path, ": triangle ", t, " references vertex ", v,
             ", but there are ", npoints, " points");
    }
  check_arrays(fn, path, "point data", point_data, npoints, "point");
  if (ntris == 0 && !cell_data.empty())
    fail(LBIB_EINVAL, fn, " ", path, ": cell data '", cell_data.front().name,
         "' given for a point set without triangles (give it as point data)");
  check_arrays(fn, path, "cell data", cell_data, ntris, "triangle");

  const int64_t nverts = ntris == 0 ? npoints : 0;
  Appended app(options);
  double time = 0;
  std::string xml = file_open("PolyData", options);
  xml += "  <PolyData>\n";
  xml += field_data(app, options, time);
  xml += "    <Piece NumberOfPoints=\"" + std::to_string(npoints) + "\" NumberOfVerts=\"" +
         std::to_string(nverts) + "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"" +
         std::to_string(ntris) + "\">\n";
  xml += data_section("PointData", point_data, app, options.precision, "      ");
  xml += data_section("CellData", cell_data, app, options.precision, "      ");
  xml += "      <Points>\n        " +
         app.add("Points", 3, reals(xyz, 3 * npoints, options.precision)) + "      </Points>\n";
  if (nverts > 0) {
    // One add per statement: the offsets must grow in the order of the elements.
    xml += "      <Verts>\n        " + app.add("connectivity", 1, sequence(nverts, 0, 1));
    xml += "        " + app.add("offsets", 1, sequence(nverts, 1, 1)) + "      </Verts>\n";
  }
  if (ntris > 0) {
    Source conn{Kind::Int32AsInt64};
    conn.ints = tris;
    conn.count = 3 * ntris;
    xml += "      <Polys>\n        " + app.add("connectivity", 1, conn);
    xml += "        " + app.add("offsets", 1, sequence(ntris, 3, 3)) + "      </Polys>\n";
  }
  xml += "    </Piece>\n  </PolyData>\n";
  write_file(path, xml, app);
}

void write_pvd(const std::string& path, const std::vector<PvdEntry>& entries) {
  std::string xml =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" "
      "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <Collection>\n";
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const PvdEntry& e = entries[i];
    if (!std::isfinite(e.time))
      fail(LBIB_EINVAL, "write_pvd ", path, ": entry ", i, " has time ", e.time);
    if (e.file.empty()) fail(LBIB_EINVAL, "write_pvd ", path, ": entry ", i, " has no file name");
    if (has_control_chars(e.file))
      fail(LBIB_EINVAL, "write_pvd ", path, ": entry ", i, " file name '", e.file,
           "' contains control characters");
    if (e.part < 0) fail(LBIB_EINVAL, "write_pvd ", path, ": entry ", i, " has part ", e.part);
    xml += "    <DataSet timestep=\"" + format_real(e.time) + "\" group=\"\" part=\"" +
           std::to_string(e.part) + "\" file=\"" + xml_escape(e.file) + "\"/>\n";
  }
  xml += "  </Collection>\n</VTKFile>\n";
  write_file_atomic(path, xml);
}

}  // namespace lbib::io
