// HDF5 dataset format v1: writer, reader, schema checks, virtual index (HDF5 C API, serial library).
#include "pdma/datafile/dataset.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <system_error>
#include <utility>

#include <hdf5.h>

#include "pdma/core/error.hpp"
#include "pdma/core/hdf5.hpp"

namespace pdma::dataset {
namespace {

// ---------------------------------------------------------------------------------------------------------------
// Small RAII and error helpers.

using hdf5::Handle;
using hdf5::quiet_hdf5;

[[noreturn]] void fail_write(const std::filesystem::path& path, const std::string& what) {
  throw std::runtime_error(path.string() + ": HDF5 write failed: " + what);
}

hid_t check_id(hid_t id, const std::filesystem::path& path, const char* what) {
  if (id < 0) fail_write(path, what);
  return id;
}
void check_err(herr_t r, const std::filesystem::path& path, const char* what) {
  if (r < 0) fail_write(path, what);
}

void fsync_path(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

// ---------------------------------------------------------------------------------------------------------------
// The seven columns.

/// Columns from this index on (optimal, topology_id, removed_links) may be absent from a file.
constexpr std::size_t kFirstOptionalColumn = 4;

struct Column {
  const char* name;
  int rank;          // 1 or 2
  hid_t file_type;   // little-endian type in the file
  hid_t mem_type;    // native type in memory
  H5T_class_t cls;
  std::size_t size;  // bytes per element
  H5T_sign_t sign;   // for integers
};

/// Width of a column (elements per row): M, N or 1.
hsize_t column_width(int index, int n_agents) {
  if (index == 0) return static_cast<hsize_t>(n_agents) * static_cast<hsize_t>(n_agents + 1) / 2;
  if (index == 1) return static_cast<hsize_t>(n_agents);
  return 1;
}

const std::array<Column, 7>& columns() {
  quiet_hdf5();
  static const std::array<Column, 7> cols = {{
      {"laplacian", 2, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, H5T_FLOAT, 4, H5T_SGN_ERROR},
      {"pinning", 2, H5T_STD_U8LE, H5T_NATIVE_UINT8, H5T_INTEGER, 1, H5T_SGN_NONE},
      {"rate", 1, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, H5T_FLOAT, 8, H5T_SGN_ERROR},
      {"cardinality", 1, H5T_STD_U8LE, H5T_NATIVE_UINT8, H5T_INTEGER, 1, H5T_SGN_NONE},
      {"optimal", 1, H5T_STD_U8LE, H5T_NATIVE_UINT8, H5T_INTEGER, 1, H5T_SGN_NONE},
      {"topology_id", 1, H5T_STD_U32LE, H5T_NATIVE_UINT32, H5T_INTEGER, 4, H5T_SGN_NONE},
      {"removed_links", 1, H5T_STD_U16LE, H5T_NATIVE_UINT16, H5T_INTEGER, 2, H5T_SGN_NONE},
  }};
  return cols;
}

const void* column_data(const Rows& r, int index, std::size_t row) {
  const std::size_t w = column_width(index, r.n_agents);
  switch (index) {
    case 0: return r.laplacian.data() + row * w;
    case 1: return r.pinning.data() + row * w;
    case 2: return r.rate.data() + row;
    case 3: return r.cardinality.data() + row;
    case 4: return r.optimal.data() + row;
    case 5: return r.topology_id.data() + row;
    default: return r.removed_links.data() + row;
  }
}

// ---------------------------------------------------------------------------------------------------------------
// Attributes.

void write_attr_raw(hid_t loc, const char* name, hid_t file_type, hid_t mem_type, const void* value,
                    const std::filesystem::path& path) {
  if (H5Aexists(loc, name) > 0) {
    Handle a(check_id(H5Aopen(loc, name, H5P_DEFAULT), path, name), H5Aclose);
    check_err(H5Awrite(a.get(), mem_type, value), path, name);
    return;
  }
  Handle space(check_id(H5Screate(H5S_SCALAR), path, name), H5Sclose);
  Handle a(check_id(H5Acreate2(loc, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), path, name), H5Aclose);
  check_err(H5Awrite(a.get(), mem_type, value), path, name);
}

void write_attr_string(hid_t loc, const char* name, const std::string& value, const std::filesystem::path& path) {
  Handle type(check_id(H5Tcopy(H5T_C_S1), path, name), H5Tclose);
  check_err(H5Tset_size(type.get(), H5T_VARIABLE), path, name);
  check_err(H5Tset_cset(type.get(), H5T_CSET_UTF8), path, name);
  const char* p = value.c_str();
  write_attr_raw(loc, name, type.get(), type.get(), &p, path);
}
void write_attr_i32(hid_t loc, const char* name, std::int32_t v, const std::filesystem::path& path) {
  write_attr_raw(loc, name, H5T_STD_I32LE, H5T_NATIVE_INT32, &v, path);
}
void write_attr_i64(hid_t loc, const char* name, std::int64_t v, const std::filesystem::path& path) {
  write_attr_raw(loc, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &v, path);
}
void write_attr_u64(hid_t loc, const char* name, std::uint64_t v, const std::filesystem::path& path) {
  write_attr_raw(loc, name, H5T_STD_U64LE, H5T_NATIVE_UINT64, &v, path);
}
void write_attr_u8(hid_t loc, const char* name, bool v, const std::filesystem::path& path) {
  const std::uint8_t b = v ? 1 : 0;
  write_attr_raw(loc, name, H5T_STD_U8LE, H5T_NATIVE_UINT8, &b, path);
}
void write_attr_f64(hid_t loc, const char* name, double v, const std::filesystem::path& path) {
  write_attr_raw(loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &v, path);
}

void write_attributes(hid_t root, const Attributes& a, const std::filesystem::path& path) {
  write_attr_string(root, "format", std::string(kFormatName), path);
  write_attr_i32(root, "format_version", kFormatVersion, path);
  write_attr_i32(root, "n_agents", a.n_agents, path);
  write_attr_string(root, "topology_model", a.topology_model, path);
  if (a.ws_k) write_attr_i32(root, "ws_k", *a.ws_k, path);
  if (a.ws_p) write_attr_f64(root, "ws_p", *a.ws_p, path);
  if (a.er_p) write_attr_f64(root, "er_p", *a.er_p, path);
  if (a.ba_m) write_attr_i32(root, "ba_m", *a.ba_m, path);
  write_attr_i64(root, "n_topologies", a.n_topologies, path);
  write_attr_u8(root, "include_disconnected", a.include_disconnected, path);
  write_attr_u8(root, "dedupe", a.dedupe, path);
  write_attr_f64(root, "control_gain", a.control_gain, path);
  write_attr_f64(root, "pinning_gain", a.pinning_gain, path);
  write_attr_f64(root, "rho_star", a.rho_star, path);
  write_attr_u64(root, "seed", a.seed, path);
  write_attr_string(root, "labeler", a.labeler, path);
  write_attr_string(root, "created_utc", a.created_utc, path);
  write_attr_string(root, "pdma_version", a.pdma_version, path);
  write_attr_u8(root, "complete", a.complete, path);
  write_attr_string(root, "config", a.config, path);
  if (a.shard_first_topology) write_attr_i64(root, "shard_first_topology", *a.shard_first_topology, path);
  if (a.shard_n_topologies) write_attr_i64(root, "shard_n_topologies", *a.shard_n_topologies, path);
}

/// Reading side: every problem is an InputError "<file>: <what>".
class AttrReader {
 public:
  AttrReader(hid_t loc, std::string file) : loc_(loc), file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& msg) const { throw InputError(file_ + ": " + msg); }

  bool exists(const char* name) const { return H5Aexists(loc_, name) > 0; }

  Handle open(const char* name, H5T_class_t want, const char* want_text) const {
    if (!exists(name)) fail(std::string("missing root attribute '") + name + "'");
    Handle a(H5Aopen(loc_, name, H5P_DEFAULT), H5Aclose);
    if (!a.valid()) fail(std::string("cannot open root attribute '") + name + "'");
    Handle space(H5Aget_space(a.get()), H5Sclose);
    if (!space.valid() || H5Sget_simple_extent_npoints(space.get()) != 1)
      fail(std::string("root attribute '") + name + "': expected a single value");
    Handle type(H5Aget_type(a.get()), H5Tclose);
    if (!type.valid()) fail(std::string("root attribute '") + name + "': unreadable type");
    const H5T_class_t cls = H5Tget_class(type.get());
    const bool ok = cls == want || (want == H5T_FLOAT && cls == H5T_INTEGER);
    if (!ok) fail(std::string("root attribute '") + name + "': expected " + want_text);
    return a;
  }

  std::string str(const char* name) const {
    Handle a = open(name, H5T_STRING, "a string");
    Handle type(H5Aget_type(a.get()), H5Tclose);
    if (H5Tis_variable_str(type.get()) > 0) {
      Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
      H5Tset_size(mem.get(), H5T_VARIABLE);
      H5Tset_cset(mem.get(), H5Tget_cset(type.get()));
      char* p = nullptr;
      if (H5Aread(a.get(), mem.get(), &p) < 0) fail(std::string("root attribute '") + name + "': unreadable");
      std::string s = p ? p : "";
      Handle space(H5Aget_space(a.get()), H5Sclose);
      H5Dvlen_reclaim(mem.get(), space.get(), H5P_DEFAULT, &p);
      return s;
    }
    const std::size_t n = H5Tget_size(type.get());
    std::string s(n, '\0');
    Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mem.get(), n);
    if (H5Aread(a.get(), mem.get(), s.data()) < 0) fail(std::string("root attribute '") + name + "': unreadable");
    s.resize(std::strlen(s.c_str()));
    return s;
  }

  std::int64_t i64(const char* name) const {
    Handle a = open(name, H5T_INTEGER, "an integer");
    std::int64_t v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0) fail(std::string("root attribute '") + name + "': unreadable");
    return v;
  }
  std::uint64_t u64(const char* name) const {
    Handle a = open(name, H5T_INTEGER, "an integer");
    std::uint64_t v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_UINT64, &v) < 0) fail(std::string("root attribute '") + name + "': unreadable");
    return v;
  }
  double f64(const char* name) const {
    Handle a = open(name, H5T_FLOAT, "a number");
    double v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, &v) < 0) fail(std::string("root attribute '") + name + "': unreadable");
    if (!std::isfinite(v))
      fail(std::string("root attribute '") + name + "': expected a finite number, got " + std::to_string(v));
    return v;
  }
  bool flag(const char* name) const {
    const std::int64_t v = i64(name);
    if (v != 0 && v != 1) fail(std::string("root attribute '") + name + "': expected 0 or 1, got " + std::to_string(v));
    return v == 1;
  }

 private:
  hid_t loc_;
  std::string file_;
};

Attributes read_attributes_from(hid_t root, const std::string& file) {
  AttrReader r(root, file);
  Attributes a;
  if (!r.exists("format"))
    r.fail("not a pdma dataset (no root attribute 'format'; expected format = \"" + std::string(kFormatName) + "\")");
  const std::string format = r.str("format");
  if (format != kFormatName)
    r.fail("not a pdma dataset: root attribute 'format' is \"" + format + "\", expected \"" +
           std::string(kFormatName) + "\"");
  const std::int64_t version = r.i64("format_version");
  if (version != kFormatVersion)
    r.fail("format_version " + std::to_string(version) + " is not supported (this pdma reads version " +
           std::to_string(kFormatVersion) + ")");
  a.format_version = static_cast<int>(version);
  const std::int64_t n = r.i64("n_agents");
  if (n < 1 || n > 255) r.fail("root attribute 'n_agents': expected 1..255, got " + std::to_string(n));
  a.n_agents = static_cast<int>(n);
  // Generator provenance: optional (a file written by another tool needs only the format, N and the gains); an
  // absent attribute keeps its default and is listed in `unknown`.
  auto known = [&](const char* name) {
    if (r.exists(name)) return true;
    a.unknown.emplace_back(name);
    return false;
  };
  if (known("topology_model")) {
    a.topology_model = r.str("topology_model");
    if (a.topology_model == "watts_strogatz") {
      a.ws_k = static_cast<int>(r.i64("ws_k"));
      a.ws_p = r.f64("ws_p");
    } else if (a.topology_model == "erdos_renyi") {
      a.er_p = r.f64("er_p");
    } else if (a.topology_model == "barabasi_albert") {
      a.ba_m = static_cast<int>(r.i64("ba_m"));
    } else {
      r.fail("root attribute 'topology_model': expected \"watts_strogatz\", \"erdos_renyi\" or \"barabasi_albert\", "
             "got \"" + a.topology_model + "\"");
    }
  }
  if (known("n_topologies")) {
    a.n_topologies = r.i64("n_topologies");
    if (a.n_topologies < 0) r.fail("root attribute 'n_topologies': expected >= 0");
  }
  if (known("include_disconnected")) a.include_disconnected = r.flag("include_disconnected");
  if (known("dedupe")) a.dedupe = r.flag("dedupe");
  a.control_gain = r.f64("control_gain");
  a.pinning_gain = r.f64("pinning_gain");
  a.rho_star = r.f64("rho_star");
  if (!(a.control_gain > 0) || !(a.pinning_gain > 0) || !(a.rho_star > 0))
    r.fail("root attributes 'control_gain', 'pinning_gain', 'rho_star': expected values > 0");
  if (known("seed")) a.seed = r.u64("seed");
  if (known("labeler")) {
    a.labeler = r.str("labeler");
    if (a.labeler != "exact" && a.labeler != "ga")
      r.fail("root attribute 'labeler': expected \"exact\" or \"ga\", got \"" + a.labeler + "\"");
  }
  if (known("created_utc")) a.created_utc = r.str("created_utc");
  if (known("pdma_version")) a.pdma_version = r.str("pdma_version");
  a.complete = known("complete") ? r.flag("complete") : true;
  if (known("config")) a.config = r.str("config");
  if (r.exists("shard_first_topology") || r.exists("shard_n_topologies")) {
    a.shard_first_topology = r.i64("shard_first_topology");
    a.shard_n_topologies = r.i64("shard_n_topologies");
    if (*a.shard_first_topology < 0 || *a.shard_n_topologies < 0 ||
        *a.shard_first_topology + *a.shard_n_topologies > a.n_topologies)
      r.fail("shard range [" + std::to_string(*a.shard_first_topology) + ", +" +
             std::to_string(*a.shard_n_topologies) + ") outside [0, n_topologies)");
  }
  return a;
}

/// Opens a file read-only with a clear message for a missing or non-HDF5 file.
Handle open_for_reading(const std::filesystem::path& path) {
  quiet_hdf5();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path.string() + ": no such file");
  if (std::filesystem::is_directory(path, ec)) throw InputError(path.string() + ": is a directory, not a dataset file");
  const htri_t is = H5Fis_hdf5(path.c_str());
  if (is <= 0) throw InputError(path.string() + ": not an HDF5 file (expected a pdma dataset, format v1)");
  Handle f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!f.valid()) throw InputError(path.string() + ": cannot open as HDF5 (corrupted or truncated file?)");
  return f;
}

/// Creates `path` (truncating) with the root attributes; returns the open file.
Handle create_with_attributes(const std::filesystem::path& path, const Attributes& attrs) {
  quiet_hdf5();
  if (attrs.n_agents < 1 || attrs.n_agents > 255)
    throw std::invalid_argument("dataset: n_agents must be 1..255, got " + std::to_string(attrs.n_agents));
  Handle f(check_id(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), path, "create file"),
           H5Fclose);
  write_attributes(f.get(), attrs, path);
  return f;
}

std::string sibling_tmp(const std::filesystem::path& path) { return path.string() + ".tmp"; }

void rename_durably(const std::filesystem::path& from, const std::filesystem::path& to) {
  fsync_path(from);
  if (std::rename(from.c_str(), to.c_str()) != 0)
    throw std::runtime_error(from.string() + ": cannot rename to " + to.string() + ": " + std::strerror(errno));
  const std::filesystem::path dir = to.has_parent_path() ? to.parent_path() : std::filesystem::path(".");
  fsync_path(dir);
}

}  // namespace

// -------------------------------------------------------------------------------------------------------------------
// Rows.

void Rows::clear() noexcept {
  laplacian.clear();
  pinning.clear();
  rate.clear();
  cardinality.clear();
  optimal.clear();
  topology_id.clear();
  removed_links.clear();
}

void Rows::resize(std::size_t count) {
  laplacian.resize(count * laplacian_size());
  pinning.resize(count * static_cast<std::size_t>(n_agents));
  rate.resize(count);
  cardinality.resize(count);
  optimal.resize(count);
  topology_id.resize(count);
  removed_links.resize(count);
}

void Rows::push_back_from(const Rows& o, std::size_t i) {
  if (o.n_agents != n_agents) throw std::invalid_argument("Rows::push_back_from: different n_agents");
  const std::size_t m = laplacian_size();
  const std::size_t n = static_cast<std::size_t>(n_agents);
  laplacian.insert(laplacian.end(), o.laplacian.begin() + static_cast<std::ptrdiff_t>(i * m),
                   o.laplacian.begin() + static_cast<std::ptrdiff_t>((i + 1) * m));
  pinning.insert(pinning.end(), o.pinning.begin() + static_cast<std::ptrdiff_t>(i * n),
                 o.pinning.begin() + static_cast<std::ptrdiff_t>((i + 1) * n));
  rate.push_back(o.rate[i]);
  cardinality.push_back(o.cardinality[i]);
  optimal.push_back(o.optimal[i]);
  topology_id.push_back(o.topology_id[i]);
  removed_links.push_back(o.removed_links[i]);
}

void Rows::check_shapes() const {
  const std::size_t s = size();
  if (n_agents < 1 || laplacian.size() != s * laplacian_size() ||
      pinning.size() != s * static_cast<std::size_t>(n_agents) || cardinality.size() != s || optimal.size() != s ||
      topology_id.size() != s || removed_links.size() != s)
    throw std::invalid_argument("dataset Rows: column lengths disagree with " + std::to_string(s) +
                                " samples of N = " + std::to_string(n_agents));
}

// -------------------------------------------------------------------------------------------------------------------
// Reader.

struct DatasetReader::Impl {
  std::filesystem::path path;
  Handle file;
  std::array<Handle, 7> dsets;
  Attributes attrs;
  std::int64_t n = 0;

  [[noreturn]] void fail(const std::string& msg) const { throw InputError(path.string() + ": " + msg); }

  void read_column(int index, std::int64_t begin, std::int64_t end, void* out, hid_t mem_type) const {
    if (begin < 0 || end < begin || end > n)
      throw std::out_of_range(path.string() + ": rows [" + std::to_string(begin) + ", " + std::to_string(end) +
                              ") outside [0, " + std::to_string(n) + ")");
    if (end == begin) return;
    const Column& c = columns()[static_cast<std::size_t>(index)];
    if (!dsets[static_cast<std::size_t>(index)].valid()) {  // an absent optional column reads as zeros
      std::memset(out, 0, static_cast<std::size_t>(end - begin) * column_width(index, attrs.n_agents) * c.size);
      return;
    }
    const hsize_t w = column_width(index, attrs.n_agents);
    hsize_t start[2] = {static_cast<hsize_t>(begin), 0};
    hsize_t count[2] = {static_cast<hsize_t>(end - begin), w};
    Handle fspace(H5Dget_space(dsets[static_cast<std::size_t>(index)].get()), H5Sclose);
    Handle mspace(H5Screate_simple(c.rank, count, nullptr), H5Sclose);
    if (!fspace.valid() || !mspace.valid() ||
        H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) < 0 ||
        H5Dread(dsets[static_cast<std::size_t>(index)].get(), mem_type, mspace.get(), fspace.get(), H5P_DEFAULT,
                out) < 0)
      fail(std::string("cannot read dataset '") + c.name + "' rows [" + std::to_string(begin) + ", " +
           std::to_string(end) + ") (corrupted file?)");
  }
};

DatasetReader::DatasetReader(const std::filesystem::path& path) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.path = path;
  d.file = open_for_reading(path);
  Handle root(H5Gopen2(d.file.get(), "/", H5P_DEFAULT), H5Gclose);
  if (!root.valid()) d.fail("cannot open the root group (corrupted file?)");
  d.attrs = read_attributes_from(root.get(), path.string());
  const int n_agents = d.attrs.n_agents;
  for (std::size_t i = 0; i < 7; ++i) {
    const Column& c = columns()[i];
    if (H5Lexists(d.file.get(), c.name, H5P_DEFAULT) <= 0) {
      // optimal, topology_id, removed_links: generator provenance, read as zeros when absent.
      if (i >= kFirstOptionalColumn) continue;
      d.fail(std::string("missing dataset '") + c.name + "'");
    }
    d.dsets[i] = Handle(H5Dopen2(d.file.get(), c.name, H5P_DEFAULT), H5Dclose);
    if (!d.dsets[i].valid()) d.fail(std::string("cannot open dataset '") + c.name + "' (corrupted file?)");
    Handle type(H5Dget_type(d.dsets[i].get()), H5Tclose);
    const bool type_ok = type.valid() && H5Tget_class(type.get()) == c.cls && H5Tget_size(type.get()) == c.size &&
                         (c.cls != H5T_INTEGER || H5Tget_sign(type.get()) == c.sign);
    if (!type_ok) {
      static const char* kTypeText[7] = {"float32", "uint8", "float64", "uint8", "uint8", "uint32", "uint16"};
      d.fail(std::string("dataset '") + c.name + "': expected element type " + kTypeText[i]);
    }
    Handle space(H5Dget_space(d.dsets[i].get()), H5Sclose);
    const int rank = space.valid() ? H5Sget_simple_extent_ndims(space.get()) : -1;
    if (rank != c.rank)
      d.fail(std::string("dataset '") + c.name + "': expected " + std::to_string(c.rank) + " dimension(s), got " +
             std::to_string(rank));
    hsize_t dims[2] = {0, 0};
    H5Sget_simple_extent_dims(space.get(), dims, nullptr);
    const hsize_t w = column_width(static_cast<int>(i), n_agents);
    if (c.rank == 2 && dims[1] != w)
      d.fail(std::string("dataset '") + c.name + "': expected " + std::to_string(w) + " columns for N = " +
             std::to_string(n_agents) + ", got " + std::to_string(dims[1]));
    const auto rows = static_cast<std::int64_t>(dims[0]);
    if (i == 0) {
      d.n = rows;
    } else if (rows != d.n) {
      d.fail(std::string("dataset '") + c.name + "' has " + std::to_string(rows) + " rows, 'laplacian' has " +
             std::to_string(d.n));
    }
  }
  // An incomplete run's index refers to part files: refuse early if one is missing (HDF5 would read zeros).
  Handle dcpl(H5Dget_create_plist(d.dsets[0].get()), H5Pclose);
  if (dcpl.valid() && H5Pget_layout(dcpl.get()) == H5D_VIRTUAL) {
    std::size_t count = 0;
    H5Pget_virtual_count(dcpl.get(), &count);
    const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
    for (std::size_t i = 0; i < count; ++i) {
      const ssize_t len = H5Pget_virtual_filename(dcpl.get(), i, nullptr, 0);
      std::string name(static_cast<std::size_t>(std::max<ssize_t>(len, 0)) + 1, '\0');
      H5Pget_virtual_filename(dcpl.get(), i, name.data(), name.size());
      name.resize(std::strlen(name.c_str()));
      const std::filesystem::path p(name);
      std::error_code ec;
      if (!std::filesystem::exists(p.is_absolute() ? p : dir / p, ec))
        d.fail("incomplete dataset: its part file '" + name +
               "' is missing (the .parts directory next to it was moved or deleted)");
    }
  }
}

DatasetReader::~DatasetReader() = default;
DatasetReader::DatasetReader(DatasetReader&&) noexcept = default;
DatasetReader& DatasetReader::operator=(DatasetReader&&) noexcept = default;

const std::filesystem::path& DatasetReader::path() const noexcept { return impl_->path; }
const Attributes& DatasetReader::attributes() const noexcept { return impl_->attrs; }
int DatasetReader::n_agents() const noexcept { return impl_->attrs.n_agents; }
std::int64_t DatasetReader::n_samples() const noexcept { return impl_->n; }
bool DatasetReader::complete() const noexcept { return impl_->attrs.complete; }
bool DatasetReader::has_column(std::string_view name) const noexcept {
  for (std::size_t i = 0; i < 7; ++i)
    if (kDatasetNames[i] == name) return impl_->dsets[i].valid();
  return false;
}

void DatasetReader::read(std::int64_t begin, std::int64_t end, Rows& out) const {
  out.n_agents = n_agents();
  if (begin < 0 || end < begin || end > impl_->n)
    throw std::out_of_range(impl_->path.string() + ": rows [" + std::to_string(begin) + ", " + std::to_string(end) +
                            ") outside [0, " + std::to_string(impl_->n) + ")");
  out.resize(static_cast<std::size_t>(end - begin));
  read_laplacian(begin, end, out.laplacian.data());
  read_pinning(begin, end, out.pinning.data());
  read_rate(begin, end, out.rate.data());
  read_cardinality(begin, end, out.cardinality.data());
  read_optimal(begin, end, out.optimal.data());
  read_topology_id(begin, end, out.topology_id.data());
  read_removed_links(begin, end, out.removed_links.data());
}

Rows DatasetReader::read(std::int64_t begin, std::int64_t end) const {
  Rows r(n_agents());
  read(begin, end, r);
  return r;
}

namespace {
/// Refuses a NaN or infinite value read from a float column (a corrupted or hand-edited file): names the row.
template <class T>
void check_finite(const std::filesystem::path& path, const char* column, std::int64_t begin, std::int64_t end,
                  std::size_t width, const T* v) {
  const std::size_t count = static_cast<std::size_t>(end - begin) * width;
  for (std::size_t i = 0; i < count; ++i)
    if (!std::isfinite(v[i]))
      throw InputError(path.string() + ": dataset '" + column + "' row " +
                       std::to_string(begin + static_cast<std::int64_t>(i / width)) + ", column " +
                       std::to_string(i % width) + ": expected a finite number, got " + std::to_string(v[i]));
}
}  // namespace

void DatasetReader::read_laplacian(std::int64_t b, std::int64_t e, float* out) const {
  impl_->read_column(0, b, e, out, H5T_NATIVE_FLOAT);
  check_finite(impl_->path, "laplacian", b, e, column_width(0, impl_->attrs.n_agents), out);
}
void DatasetReader::read_pinning(std::int64_t b, std::int64_t e, std::uint8_t* out) const {
  impl_->read_column(1, b, e, out, H5T_NATIVE_UINT8);
}
void DatasetReader::read_rate(std::int64_t b, std::int64_t e, double* out) const {
  impl_->read_column(2, b, e, out, H5T_NATIVE_DOUBLE);
  check_finite(impl_->path, "rate", b, e, 1, out);
}
void DatasetReader::read_cardinality(std::int64_t b, std::int64_t e, std::uint8_t* out) const {
  impl_->read_column(3, b, e, out, H5T_NATIVE_UINT8);
}
void DatasetReader::read_optimal(std::int64_t b, std::int64_t e, std::uint8_t* out) const {
  impl_->read_column(4, b, e, out, H5T_NATIVE_UINT8);
}
void DatasetReader::read_topology_id(std::int64_t b, std::int64_t e, std::uint32_t* out) const {
  impl_->read_column(5, b, e, out, H5T_NATIVE_UINT32);
}
void DatasetReader::read_removed_links(std::int64_t b, std::int64_t e, std::uint16_t* out) const {
  impl_->read_column(6, b, e, out, H5T_NATIVE_UINT16);
}

std::string DatasetReader::content_hash() const {
  Sha256 sha;
  std::vector<unsigned char> buf;
  constexpr std::int64_t kBlock = 1 << 16;
  for (int i = 0; i < 7; ++i) {
    const Column& c = columns()[static_cast<std::size_t>(i)];
    if (!impl_->dsets[static_cast<std::size_t>(i)].valid()) continue;  // absent optional column
    const std::size_t row_bytes = column_width(i, n_agents()) * c.size;
    for (std::int64_t b = 0; b < impl_->n; b += kBlock) {
      const std::int64_t e = std::min(impl_->n, b + kBlock);
      buf.resize(static_cast<std::size_t>(e - b) * row_bytes);
      impl_->read_column(i, b, e, buf.data(), c.file_type);  // little-endian bytes whatever the host
      sha.update(buf.data(), buf.size());
    }
  }
  return sha.hex();
}

void require_provenance(const Attributes& a, const std::filesystem::path& path) {
  if (!a.unknown.empty())
    throw InputError(path.string() + ": missing root attribute '" + a.unknown.front() +
                     "' (resuming or merging a run needs the provenance pdma generate writes)");
}

Attributes read_attributes(const std::filesystem::path& path) {
  Handle f = open_for_reading(path);
  Handle root(H5Gopen2(f.get(), "/", H5P_DEFAULT), H5Gclose);
  if (!root.valid()) throw InputError(path.string() + ": cannot open the root group (corrupted file?)");
  return read_attributes_from(root.get(), path.string());
}

// -------------------------------------------------------------------------------------------------------------------
// Writer.

struct DatasetWriter::Impl {
  std::filesystem::path path;
  Handle file;
  std::array<Handle, 7> dsets;
  int n_agents = 0;
  std::int64_t n = 0;
};

DatasetWriter::DatasetWriter(const std::filesystem::path& path, const Attributes& attributes, std::size_t chunk_rows)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.path = path;
  d.n_agents = attributes.n_agents;
  d.file = create_with_attributes(path, attributes);
  const hsize_t m = column_width(0, d.n_agents);
  if (chunk_rows == 0) chunk_rows = std::clamp<std::size_t>((1u << 20) / (m * 4), 256, 65536);
  for (std::size_t i = 0; i < 7; ++i) {
    const Column& c = columns()[i];
    const hsize_t w = column_width(static_cast<int>(i), d.n_agents);
    hsize_t dims[2] = {0, w};
    hsize_t maxdims[2] = {H5S_UNLIMITED, w};
    hsize_t chunk[2] = {static_cast<hsize_t>(chunk_rows), w};
    Handle space(check_id(H5Screate_simple(c.rank, dims, maxdims), path, c.name), H5Sclose);
    Handle dcpl(check_id(H5Pcreate(H5P_DATASET_CREATE), path, c.name), H5Pclose);
    check_err(H5Pset_chunk(dcpl.get(), c.rank, chunk), path, c.name);
    d.dsets[i] = Handle(check_id(H5Dcreate2(d.file.get(), c.name, c.file_type, space.get(), H5P_DEFAULT, dcpl.get(),
                                            H5P_DEFAULT),
                                 path, c.name),
                        H5Dclose);
  }
  check_err(H5Fflush(d.file.get(), H5F_SCOPE_GLOBAL), path, "flush");
}

DatasetWriter::~DatasetWriter() {
  if (impl_) {
    try {
      close();
    } catch (...) {
    }
  }
}
DatasetWriter::DatasetWriter(DatasetWriter&&) noexcept = default;
DatasetWriter& DatasetWriter::operator=(DatasetWriter&&) noexcept = default;

std::int64_t DatasetWriter::n_samples() const noexcept { return impl_->n; }

void DatasetWriter::append(const Rows& rows, std::size_t begin, std::size_t end) {
  Impl& d = *impl_;
  if (!d.file.valid()) throw std::logic_error("DatasetWriter::append after close");
  if (rows.n_agents != d.n_agents)
    throw std::invalid_argument("DatasetWriter::append: rows have N = " + std::to_string(rows.n_agents) +
                                ", the file N = " + std::to_string(d.n_agents));
  rows.check_shapes();
  end = std::min(end, rows.size());
  if (begin >= end) return;
  const hsize_t count = end - begin;
  for (std::size_t i = 0; i < 7; ++i) {
    const Column& c = columns()[i];
    const hsize_t w = column_width(static_cast<int>(i), d.n_agents);
    hsize_t new_dims[2] = {static_cast<hsize_t>(d.n) + count, w};
    check_err(H5Dset_extent(d.dsets[i].get(), new_dims), d.path, c.name);
    Handle fspace(check_id(H5Dget_space(d.dsets[i].get()), d.path, c.name), H5Sclose);
    hsize_t start[2] = {static_cast<hsize_t>(d.n), 0};
    hsize_t cnt[2] = {count, w};
    check_err(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start, nullptr, cnt, nullptr), d.path, c.name);
    Handle mspace(check_id(H5Screate_simple(c.rank, cnt, nullptr), d.path, c.name), H5Sclose);
    check_err(H5Dwrite(d.dsets[i].get(), c.mem_type, mspace.get(), fspace.get(), H5P_DEFAULT,
                       column_data(rows, static_cast<int>(i), begin)),
              d.path, c.name);
  }
  d.n += static_cast<std::int64_t>(count);
  check_err(H5Fflush(d.file.get(), H5F_SCOPE_GLOBAL), d.path, "flush");
}

void DatasetWriter::set_complete() {
  Impl& d = *impl_;
  if (!d.file.valid()) throw std::logic_error("DatasetWriter::set_complete after close");
  write_attr_u8(d.file.get(), "complete", true, d.path);
  check_err(H5Fflush(d.file.get(), H5F_SCOPE_GLOBAL), d.path, "flush");
}

void DatasetWriter::close() {
  Impl& d = *impl_;
  if (!d.file.valid()) return;
  for (auto& h : d.dsets) h.reset();
  if (d.file.close() < 0) fail_write(d.path, "close");
  fsync_path(d.path);
}

// -------------------------------------------------------------------------------------------------------------------
// Virtual index.

void write_virtual_index(const std::filesystem::path& path, const Attributes& attributes,
                         const std::vector<IndexPart>& parts) {
  const std::filesystem::path tmp = sibling_tmp(path);
  std::int64_t total = 0;
  for (const auto& p : parts) total += p.rows;
  if (total == 0) {
    DatasetWriter w(tmp, attributes);
    w.close();
    rename_durably(tmp, path);
    return;
  }
  {
    Handle f = create_with_attributes(tmp, attributes);
    for (std::size_t i = 0; i < 7; ++i) {
      const Column& c = columns()[i];
      const hsize_t w = column_width(static_cast<int>(i), attributes.n_agents);
      hsize_t dims[2] = {static_cast<hsize_t>(total), w};
      Handle dcpl(check_id(H5Pcreate(H5P_DATASET_CREATE), tmp, c.name), H5Pclose);
      hsize_t offset = 0;
      for (const auto& p : parts) {
        if (p.rows <= 0) continue;
        hsize_t start[2] = {offset, 0};
        hsize_t cnt[2] = {static_cast<hsize_t>(p.rows), w};
        Handle vspace(check_id(H5Screate_simple(c.rank, dims, nullptr), tmp, c.name), H5Sclose);
        check_err(H5Sselect_hyperslab(vspace.get(), H5S_SELECT_SET, start, nullptr, cnt, nullptr), tmp, c.name);
        Handle sspace(check_id(H5Screate_simple(c.rank, cnt, nullptr), tmp, c.name), H5Sclose);
        check_err(H5Pset_virtual(dcpl.get(), vspace.get(), p.file.c_str(), c.name, sspace.get()), tmp, c.name);
        offset += static_cast<hsize_t>(p.rows);
      }
      Handle space(check_id(H5Screate_simple(c.rank, dims, nullptr), tmp, c.name), H5Sclose);
      Handle ds(check_id(H5Dcreate2(f.get(), c.name, c.file_type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                         tmp, c.name),
                H5Dclose);
    }
    if (f.close() < 0) fail_write(tmp, "close");
  }
  rename_durably(tmp, path);
}

// -------------------------------------------------------------------------------------------------------------------
// Helpers.

std::string utc_now_iso8601() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string adjacency_key(const float* row, int n) {
  const std::size_t bits = static_cast<std::size_t>(n) * static_cast<std::size_t>(n - 1) / 2;
  std::string key((bits + 7) / 8, '\0');
  std::size_t idx = 0, bit = 0;
  for (int i = 0; i < n; ++i) {
    ++idx;  // diagonal (i, i)
    for (int j = i + 1; j < n; ++j, ++idx, ++bit)
      if (row[idx] < -0.5f) key[bit >> 3] = static_cast<char>(key[bit >> 3] | (1 << (bit & 7)));
  }
  return key;
}

}  // namespace pdma::dataset
