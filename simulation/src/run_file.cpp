// Run file writer/reader on the HDF5 C API, with small RAII handles.
#include "pdma/simulation/run_file.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <fstream>
#include <stdexcept>
#include <type_traits>

#include "pdma/core/error.hpp"
#include "pdma/core/hdf5.hpp"

namespace pdma::simulation {

namespace {

// ---- HDF5 helpers ------------------------------------------------------------------------------------------
using hdf5::Handle;
using hdf5::quiet_hdf5;

[[noreturn]] void h5fail(const std::string& where, const std::string& what) {
  throw std::runtime_error("run file " + where + ": HDF5 failed to " + what);
}

Handle checked(hid_t id, herr_t (*close)(hid_t), const std::string& where, const std::string& what) {
  if (id < 0) h5fail(where, what);
  return Handle(id, close);
}
void ok(herr_t e, const std::string& where, const std::string& what) {
  if (e < 0) h5fail(where, what);
}

Handle make_group(hid_t parent, const char* name, const std::string& where) {
  return checked(H5Gcreate2(parent, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose, where,
                 std::string("create group ") + name);
}

// An extendible dataset of `cols` columns (cols = 0: 1-D), chunked by rows.
struct Series {
  Handle dset;
  hid_t type = -1;
  hsize_t cols = 0;  // 0 = 1-D
  hsize_t cols2 = 0; // third dimension (adjacency) or 0
  hsize_t rows = 0;
  std::string name;
};

Series make_series(hid_t parent, const std::string& name, hid_t type, hsize_t cols, hsize_t cols2,
                   const std::string& where) {
  Series s;
  s.type = type;
  s.cols = cols;
  s.cols2 = cols2;
  s.name = name;
  const int rank = cols == 0 ? 1 : (cols2 == 0 ? 2 : 3);
  hsize_t dims[3] = {0, cols, cols2};
  hsize_t maxdims[3] = {H5S_UNLIMITED, cols, cols2};
  const hsize_t row_bytes = std::max<hsize_t>(1, (cols ? cols : 1) * (cols2 ? cols2 : 1)) * H5Tget_size(type);
  hsize_t chunk[3] = {std::max<hsize_t>(1, std::min<hsize_t>(4096, 65536 / row_bytes)), std::max<hsize_t>(cols, 1),
                      std::max<hsize_t>(cols2, 1)};
  Handle space = checked(H5Screate_simple(rank, dims, maxdims), H5Sclose, where, "create a dataspace");
  Handle plist = checked(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, where, "create a property list");
  ok(H5Pset_chunk(plist.get(), rank, chunk), where, "set the chunking of " + name);
  s.dset = checked(H5Dcreate2(parent, name.c_str(), type, space.get(), H5P_DEFAULT, plist.get(), H5P_DEFAULT),
                   H5Dclose, where, "create dataset " + name);
  return s;
}

void append_rows(Series& s, const void* data, hsize_t nrows, const std::string& where) {
  if (nrows == 0) return;
  const int rank = s.cols == 0 ? 1 : (s.cols2 == 0 ? 2 : 3);
  hsize_t newdims[3] = {s.rows + nrows, s.cols, s.cols2};
  ok(H5Dset_extent(s.dset.get(), newdims), where, "extend " + s.name);
  Handle fspace = checked(H5Dget_space(s.dset.get()), H5Sclose, where, "get the dataspace of " + s.name);
  hsize_t start[3] = {s.rows, 0, 0};
  hsize_t count[3] = {nrows, s.cols, s.cols2};
  ok(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start, nullptr, count, nullptr), where, "select rows");
  Handle mspace = checked(H5Screate_simple(rank, count, nullptr), H5Sclose, where, "create a memory dataspace");
  ok(H5Dwrite(s.dset.get(), s.type, mspace.get(), fspace.get(), H5P_DEFAULT, data), where, "write " + s.name);
  s.rows += nrows;
}

void write_static(hid_t parent, const char* name, hid_t type, const void* data, hsize_t n, const std::string& where) {
  Handle space = checked(H5Screate_simple(1, &n, nullptr), H5Sclose, where, "create a dataspace");
  Handle d = checked(H5Dcreate2(parent, name, type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose, where,
                   std::string("create dataset ") + name);
  if (n > 0) ok(H5Dwrite(d.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), where, std::string("write ") + name);
}

void set_attr(hid_t obj, const char* name, hid_t type, const void* value, const std::string& where) {
  if (H5Aexists(obj, name) > 0) ok(H5Adelete(obj, name), where, std::string("replace attribute ") + name);
  Handle space = checked(H5Screate(H5S_SCALAR), H5Sclose, where, "create a scalar dataspace");
  Handle a = checked(H5Acreate2(obj, name, type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose, where,
                   std::string("create attribute ") + name);
  ok(H5Awrite(a.get(), type, value), where, std::string("write attribute ") + name);
}
void set_attr(hid_t obj, const char* name, const std::string& text, const std::string& where) {
  Handle t = checked(H5Tcopy(H5T_C_S1), H5Tclose, where, "copy a string type");
  ok(H5Tset_size(t.get(), std::max<std::size_t>(1, text.size())), where, "size a string type");
  ok(H5Tset_strpad(t.get(), H5T_STR_NULLPAD), where, "pad a string type");
  const std::string v = text.empty() ? std::string(1, '\0') : text;
  set_attr(obj, name, t.get(), v.data(), where);
}
void set_attr(hid_t obj, const char* name, double v, const std::string& w) { set_attr(obj, name, H5T_NATIVE_DOUBLE, &v, w); }
void set_attr(hid_t obj, const char* name, int v, const std::string& w) { set_attr(obj, name, H5T_NATIVE_INT, &v, w); }
void set_attr_u64(hid_t obj, const char* name, std::uint64_t v, const std::string& w) {
  set_attr(obj, name, H5T_NATIVE_UINT64, &v, w);
}
void set_attr_i64(hid_t obj, const char* name, long v, const std::string& w) {
  const std::int64_t x = v;
  set_attr(obj, name, H5T_NATIVE_INT64, &x, w);
}

constexpr std::size_t kPolicyChars = 16;

}  // namespace

// ---- writer -------------------------------------------------------------------------------------------------
struct RunWriter::Impl {
  std::string where;
  RunMetadata meta;
  Handle file, g_dg, g_nodes, g_pin, g_comm, g_dec;
  Series time, omega, v, p, q, omega_nl, v_nl, node_v, pinned, rate, lambda_min;
  Series comm_time, comm_adj, comm_active;
  Series dec_time, dec_eff, dec_rate, dec_lmin, dec_lat, dec_feas, dec_set, dec_policy, dec_links;
  Handle policy_type;
  // Buffers (row-major) since the last flush.
  std::vector<double> b_time, b_omega, b_v, b_p, b_q, b_onl, b_vnl, b_node, b_rate, b_lmin;
  std::vector<std::uint8_t> b_pinned;
  std::vector<double> b_ct;
  std::vector<std::uint8_t> b_adj, b_act;
  std::vector<double> b_dt, b_de, b_dr, b_dl, b_dlat;
  std::vector<std::uint8_t> b_df, b_dset;
  std::vector<char> b_dpol;
  std::vector<std::int32_t> b_dlinks;
  double last_time = -std::numeric_limits<double>::infinity();
  // The full state at the last set_state(): written by flush() into group `state`.
  Handle g_state, d_state_x;
  bool state_dirty = false;
  double state_t = 0.0;
  Eigen::VectorXd state_x;
  std::vector<std::string> state_names;
};

RunWriter::RunWriter(const std::filesystem::path& path, const RunMetadata& meta)
    : path_(path), impl_(std::make_unique<Impl>()) {
  quiet_hdf5();
  Impl& m = *impl_;
  m.where = path.string();
  m.meta = meta;
  const int n = meta.n_dg;
  if (n < 1) throw std::invalid_argument("run file: n_dg must be >= 1, got " + std::to_string(n));
  if (meta.mp.size() != n || meta.nq.size() != n)
    throw std::invalid_argument("run file: mp and nq need one value per DG (" + std::to_string(n) + ")");
  const hid_t f = H5Fcreate(m.where.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f < 0) throw InputError(m.where + ": cannot create the run file (is the folder writable?)");
  m.file = Handle(f, H5Fclose);
  const hid_t root = m.file.get();
  const std::string& w = m.where;
  set_attr(root, "format", std::string("pdma-run"), w);
  set_attr(root, "version", kRunFormatVersion, w);
  set_attr(root, "case", meta.case_name, w);
  set_attr(root, "scenario", meta.scenario_json, w);
  set_attr_u64(root, "seed", meta.seed, w);
  set_attr(root, "policy", meta.policy, w);
  set_attr(root, "complete", 0, w);
  set_attr(root, "status", std::string("running"), w);
  set_attr(root, "n_dg", n, w);
  set_attr(root, "omega_ref", meta.omega_ref, w);
  set_attr(root, "V_ref", meta.v_ref, w);
  set_attr(root, "control_gain", meta.control_gain, w);
  set_attr(root, "pinning_gain", meta.pinning_gain, w);
  set_attr(root, "rho_star", meta.rho_star, w);
  set_attr(root, "units", meta.units, w);
  if (!meta.control_mode.empty()) set_attr(root, "control_mode", meta.control_mode, w);
  if (!meta.start.empty()) set_attr(root, "start", meta.start, w);
  if (!meta.model.empty()) set_attr(root, "model", meta.model, w);

  const hsize_t cols = static_cast<hsize_t>(n);
  m.time = make_series(root, "time", H5T_NATIVE_DOUBLE, 0, 0, w);
  m.g_dg = make_group(root, "dg", w);
  m.omega = make_series(m.g_dg.get(), "omega", H5T_NATIVE_DOUBLE, cols, 0, w);
  m.v = make_series(m.g_dg.get(), "V", H5T_NATIVE_DOUBLE, cols, 0, w);
  m.p = make_series(m.g_dg.get(), "P", H5T_NATIVE_DOUBLE, cols, 0, w);
  m.q = make_series(m.g_dg.get(), "Q", H5T_NATIVE_DOUBLE, cols, 0, w);
  m.omega_nl = make_series(m.g_dg.get(), "omega_nl", H5T_NATIVE_DOUBLE, cols, 0, w);
  m.v_nl = make_series(m.g_dg.get(), "V_nl", H5T_NATIVE_DOUBLE, cols, 0, w);
  write_static(m.g_dg.get(), "mp", H5T_NATIVE_DOUBLE, meta.mp.data(), cols, w);
  write_static(m.g_dg.get(), "nq", H5T_NATIVE_DOUBLE, meta.nq.data(), cols, w);
  if (!meta.node_ids.empty()) {
    m.g_nodes = make_group(root, "nodes", w);
    std::vector<std::int32_t> ids(meta.node_ids.begin(), meta.node_ids.end());
    write_static(m.g_nodes.get(), "ids", H5T_NATIVE_INT32, ids.data(), ids.size(), w);
    m.node_v = make_series(m.g_nodes.get(), "V", H5T_NATIVE_DOUBLE, ids.size(), 0, w);
  }
  m.g_pin = make_group(root, "pinning", w);
  m.pinned = make_series(m.g_pin.get(), "pinned", H5T_NATIVE_UINT8, cols, 0, w);
  m.rate = make_series(m.g_pin.get(), "rate", H5T_NATIVE_DOUBLE, 0, 0, w);
  m.lambda_min = make_series(m.g_pin.get(), "lambda_min", H5T_NATIVE_DOUBLE, 0, 0, w);
  m.g_comm = make_group(root, "comm", w);
  m.comm_time = make_series(m.g_comm.get(), "time", H5T_NATIVE_DOUBLE, 0, 0, w);
  m.comm_adj = make_series(m.g_comm.get(), "adjacency", H5T_NATIVE_UINT8, cols, cols, w);
  m.comm_active = make_series(m.g_comm.get(), "active", H5T_NATIVE_UINT8, cols, 0, w);
  m.g_dec = make_group(root, "decisions", w);
  m.dec_time = make_series(m.g_dec.get(), "time", H5T_NATIVE_DOUBLE, 0, 0, w);
  m.dec_eff = make_series(m.g_dec.get(), "effective_time", H5T_NATIVE_DOUBLE, 0, 0, w);
  m.dec_rate = make_series(m.g_dec.get(), "rate", H5T_NATIVE_DOUBLE, 0, 0, w);
  m.dec_lmin = make_series(m.g_dec.get(), "lambda_min", H5T_NATIVE_DOUBLE, 0, 0, w);
  m.dec_lat = make_series(m.g_dec.get(), "latency_us", H5T_NATIVE_DOUBLE, 0, 0, w);
  m.dec_feas = make_series(m.g_dec.get(), "feasible", H5T_NATIVE_UINT8, 0, 0, w);
  m.dec_links = make_series(m.g_dec.get(), "n_links", H5T_NATIVE_INT32, 0, 0, w);
  m.dec_set = make_series(m.g_dec.get(), "set", H5T_NATIVE_UINT8, cols, 0, w);
  m.policy_type = checked(H5Tcopy(H5T_C_S1), H5Tclose, w, "copy a string type");
  ok(H5Tset_size(m.policy_type.get(), kPolicyChars), w, "size a string type");
  ok(H5Tset_strpad(m.policy_type.get(), H5T_STR_NULLPAD), w, "pad a string type");
  m.dec_policy = make_series(m.g_dec.get(), "policy", m.policy_type.get(), 0, 0, w);
  flush();
}

RunWriter::~RunWriter() {
  if (impl_) {
    try {
      flush();
    } catch (...) {  // destructor: the file stays readable up to the last successful flush
    }
  }
}

long RunWriter::samples() const noexcept { return total_; }

void RunWriter::append(const RunSample& s) {
  if (!impl_) throw std::logic_error("run file: append after finish");
  Impl& m = *impl_;
  const auto n = static_cast<Eigen::Index>(m.meta.n_dg);
  auto need = [&](const Eigen::VectorXd& v, Eigen::Index size, const char* what) {
    if (v.size() != size)
      throw std::invalid_argument(std::string("run file: sample field '") + what + "' has " + std::to_string(v.size()) +
                                  " values, expected " + std::to_string(size));
  };
  need(s.omega, n, "omega");
  need(s.v, n, "V");
  need(s.p, n, "P");
  need(s.q, n, "Q");
  need(s.omega_nl, n, "omega_nl");
  need(s.v_nl, n, "V_nl");
  need(s.node_v, static_cast<Eigen::Index>(m.meta.node_ids.size()), "node_v");
  if (static_cast<Eigen::Index>(s.pinned.size()) != n)
    throw std::invalid_argument("run file: sample field 'pinned' needs one flag per DG");
  if (!(s.time > m.last_time))
    throw std::invalid_argument("run file: sample times must increase (" + std::to_string(s.time) + " after " +
                                std::to_string(m.last_time) + ")");
  m.last_time = s.time;
  m.b_time.push_back(s.time);
  auto put = [](std::vector<double>& b, const Eigen::VectorXd& v) { b.insert(b.end(), v.data(), v.data() + v.size()); };
  put(m.b_omega, s.omega);
  put(m.b_v, s.v);
  put(m.b_p, s.p);
  put(m.b_q, s.q);
  put(m.b_onl, s.omega_nl);
  put(m.b_vnl, s.v_nl);
  put(m.b_node, s.node_v);
  m.b_pinned.insert(m.b_pinned.end(), s.pinned.begin(), s.pinned.end());
  m.b_rate.push_back(s.rate);
  m.b_lmin.push_back(s.lambda_min);
  ++total_;
}

void RunWriter::record_graph(double t, const pinning::Graph& g, const std::vector<bool>& active) {
  if (!impl_) throw std::logic_error("run file: record_graph after finish");
  Impl& m = *impl_;
  const int n = m.meta.n_dg;
  if (g.n_agents() != n)
    throw std::invalid_argument("run file: graph of " + std::to_string(g.n_agents()) + " agents for " +
                                std::to_string(n) + " DGs");
  m.b_ct.push_back(t);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) m.b_adj.push_back(g.has_edge(i, j) ? 1 : 0);
  for (int i = 0; i < n; ++i) m.b_act.push_back(active.empty() || active[i] ? 1 : 0);
}

void RunWriter::record_decision(const Decision& d) {
  if (!impl_) throw std::logic_error("run file: record_decision after finish");
  Impl& m = *impl_;
  const int n = m.meta.n_dg;
  m.b_dt.push_back(d.time);
  m.b_de.push_back(d.effective_time);
  m.b_dr.push_back(d.rate);
  m.b_dl.push_back(d.lambda_min);
  m.b_dlat.push_back(d.latency_us);
  m.b_df.push_back(d.feasible ? 1 : 0);
  m.b_dlinks.push_back(d.n_links);
  std::vector<std::uint8_t> row(static_cast<std::size_t>(n), 0);
  for (int i : d.set) {
    if (i < 0 || i >= n) throw std::invalid_argument("run file: decision pins DG " + std::to_string(i + 1));
    row[i] = 1;
  }
  m.b_dset.insert(m.b_dset.end(), row.begin(), row.end());
  char name[kPolicyChars] = {};
  const std::string_view pn = to_string(d.policy);
  std::copy_n(pn.data(), std::min(pn.size(), kPolicyChars), name);
  m.b_dpol.insert(m.b_dpol.end(), name, name + kPolicyChars);
}

void RunWriter::flush() {
  if (!impl_) return;
  Impl& m = *impl_;
  const std::string& w = m.where;
  const hsize_t rows = m.b_time.size();
  // `time` is extended last: a file killed inside flush() has every series at least as long as `time`, and the
  // reader of an incomplete file keeps the first time.size() rows.
  append_rows(m.omega, m.b_omega.data(), rows, w);
  append_rows(m.v, m.b_v.data(), rows, w);
  append_rows(m.p, m.b_p.data(), rows, w);
  append_rows(m.q, m.b_q.data(), rows, w);
  append_rows(m.omega_nl, m.b_onl.data(), rows, w);
  append_rows(m.v_nl, m.b_vnl.data(), rows, w);
  if (m.node_v.dset) append_rows(m.node_v, m.b_node.data(), rows, w);
  append_rows(m.pinned, m.b_pinned.data(), rows, w);
  append_rows(m.rate, m.b_rate.data(), rows, w);
  append_rows(m.lambda_min, m.b_lmin.data(), rows, w);
  append_rows(m.time, m.b_time.data(), rows, w);
  const hsize_t k = m.b_ct.size();
  append_rows(m.comm_adj, m.b_adj.data(), k, w);
  append_rows(m.comm_active, m.b_act.data(), k, w);
  append_rows(m.comm_time, m.b_ct.data(), k, w);
  const hsize_t d = m.b_dt.size();
  append_rows(m.dec_eff, m.b_de.data(), d, w);
  append_rows(m.dec_rate, m.b_dr.data(), d, w);
  append_rows(m.dec_lmin, m.b_dl.data(), d, w);
  append_rows(m.dec_lat, m.b_dlat.data(), d, w);
  append_rows(m.dec_feas, m.b_df.data(), d, w);
  append_rows(m.dec_links, m.b_dlinks.data(), d, w);
  append_rows(m.dec_set, m.b_dset.data(), d, w);
  append_rows(m.dec_policy, m.b_dpol.data(), d, w);
  append_rows(m.dec_time, m.b_dt.data(), d, w);
  for (auto* b : {&m.b_time, &m.b_omega, &m.b_v, &m.b_p, &m.b_q, &m.b_onl, &m.b_vnl, &m.b_node, &m.b_rate, &m.b_lmin,
                  &m.b_ct, &m.b_dt, &m.b_de, &m.b_dr, &m.b_dl, &m.b_dlat})
    b->clear();
  for (auto* b : {&m.b_pinned, &m.b_adj, &m.b_act, &m.b_df, &m.b_dset}) b->clear();
  m.b_dpol.clear();
  m.b_dlinks.clear();
  if (m.state_dirty) write_state();
  ok(H5Fflush(m.file.get(), H5F_SCOPE_GLOBAL), w, "flush the file");
}

void RunWriter::set_state(double t, const Eigen::VectorXd& x, const std::vector<std::string>& names) {
  if (!impl_) throw std::logic_error("run file: set_state after finish");
  Impl& m = *impl_;
  if (static_cast<Eigen::Index>(names.size()) != x.size())
    throw std::invalid_argument("run file: set_state needs one name per state");
  if (m.d_state_x && (x.size() != m.state_x.size() || names != m.state_names))
    throw std::invalid_argument("run file: the state layout changed during the run");
  m.state_t = t;
  m.state_x = x;
  if (!m.d_state_x) m.state_names = names;
  m.state_dirty = true;
}

void RunWriter::write_state() {
  Impl& m = *impl_;
  const std::string& w = m.where;
  const hsize_t n = static_cast<hsize_t>(m.state_x.size());
  if (!m.d_state_x) {
    m.g_state = make_group(m.file.get(), "state", w);
    std::size_t len = 1;
    for (const auto& s : m.state_names) len = std::max(len, s.size());
    Handle t = checked(H5Tcopy(H5T_C_S1), H5Tclose, w, "copy a string type");
    ok(H5Tset_size(t.get(), len), w, "size a string type");
    ok(H5Tset_strpad(t.get(), H5T_STR_NULLPAD), w, "pad a string type");
    std::vector<char> buf(n * len, '\0');
    for (hsize_t i = 0; i < n; ++i) std::copy(m.state_names[i].begin(), m.state_names[i].end(), buf.begin() + i * len);
    write_static(m.g_state.get(), "names", t.get(), buf.data(), n, w);
    Handle space = checked(H5Screate_simple(1, &n, nullptr), H5Sclose, w, "create a dataspace");
    m.d_state_x = checked(H5Dcreate2(m.g_state.get(), "x", H5T_NATIVE_DOUBLE, space.get(), H5P_DEFAULT, H5P_DEFAULT,
                                     H5P_DEFAULT), H5Dclose, w, "create dataset state/x");
  }
  ok(H5Dwrite(m.d_state_x.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, m.state_x.data()), w,
     "write state/x");
  set_attr(m.g_state.get(), "time", m.state_t, w);
  m.state_dirty = false;
}

namespace {
void write_stats(hid_t root, const IntegratorStats& s, double wall, const std::string& w) {
  set_attr_i64(root, "steps", s.steps, w);
  set_attr_i64(root, "rhs_evals", s.rhs_evals, w);
  set_attr_i64(root, "jac_evals", s.jac_evals, w);
  set_attr_i64(root, "lin_setups", s.lin_setups, w);
  set_attr_i64(root, "err_test_fails", s.err_test_fails, w);
  set_attr_i64(root, "nonlin_iters", s.nonlin_iters, w);
  set_attr_i64(root, "nonlin_conv_fails", s.nonlin_conv_fails, w);
  set_attr_i64(root, "reinits", s.reinits, w);
  set_attr(root, "wall_time_s", wall, w);
}
}  // namespace

void RunWriter::finish(const IntegratorStats& stats, double wall_time_s) {
  if (!impl_) throw std::logic_error("run file: finish twice");
  Impl& m = *impl_;
  flush();
  write_stats(m.file.get(), stats, wall_time_s, m.where);
  set_attr(m.file.get(), "complete", 1, m.where);
  set_attr(m.file.get(), "status", std::string("complete"), m.where);
  ok(H5Fflush(m.file.get(), H5F_SCOPE_GLOBAL), m.where, "flush the file");
  impl_.reset();  // closes every handle, the file last (declared first)
}

void RunWriter::abort(const std::string& error, const IntegratorStats& stats, double wall_time_s) {
  if (!impl_) return;
  Impl& m = *impl_;
  flush();
  write_stats(m.file.get(), stats, wall_time_s, m.where);
  set_attr(m.file.get(), "error", error, m.where);
  set_attr(m.file.get(), "status", std::string("failed"), m.where);
  ok(H5Fflush(m.file.get(), H5F_SCOPE_GLOBAL), m.where, "flush the file");
  impl_.reset();
}

void RunWriter::interrupt(const std::string& reason, const IntegratorStats& stats, double wall_time_s) {
  if (!impl_) return;
  Impl& m = *impl_;
  flush();
  write_stats(m.file.get(), stats, wall_time_s, m.where);
  set_attr(m.file.get(), "error", reason, m.where);
  set_attr(m.file.get(), "status", std::string("interrupted"), m.where);
  ok(H5Fflush(m.file.get(), H5F_SCOPE_GLOBAL), m.where, "flush the file");
  impl_.reset();
}

// ---- reader -------------------------------------------------------------------------------------------------
namespace {

struct Reader {
  std::string where;
  Handle file;
  bool lenient = false;  // incomplete file: a series may have more rows than `time` (killed inside a flush)
  bool rows_ok(hsize_t got, hsize_t want) const { return got == want || (lenient && got > want); }

  [[noreturn]] void bad(const std::string& what) const { throw InputError(where + ": " + what); }

  bool has(const char* path) const {
    // H5Lexists on each component: "dg/omega" needs "dg" first.
    std::string p(path);
    std::size_t pos = 0;
    while (true) {
      pos = p.find('/', pos + 1);
      const std::string part = p.substr(0, pos);
      if (H5Lexists(file.get(), part.c_str(), H5P_DEFAULT) <= 0) return false;
      if (pos == std::string::npos) return true;
    }
  }
  bool has_attr(const char* name) const { return H5Aexists(file.get(), name) > 0; }

  std::string attr_string(const char* name) const {
    if (!has_attr(name)) bad(std::string("attribute '") + name + "' is missing (not a complete pdma run file?)");
    Handle a = checked(H5Aopen(file.get(), name, H5P_DEFAULT), H5Aclose, where, std::string("open attribute ") + name);
    Handle t = checked(H5Aget_type(a.get()), H5Tclose, where, "get an attribute type");
    if (H5Tget_class(t.get()) != H5T_STRING || H5Tis_variable_str(t.get()) > 0)
      bad(std::string("attribute '") + name + "' is not a fixed-length string");
    const std::size_t size = H5Tget_size(t.get());
    std::string out(size, '\0');
    ok(H5Aread(a.get(), t.get(), out.data()), where, std::string("read attribute ") + name);
    out.resize(std::strlen(out.c_str()));
    return out;
  }
  template <class T> T attr_num(const char* name, hid_t type, T fallback, bool required = true) const {
    if (!has_attr(name)) {
      if (required) bad(std::string("attribute '") + name + "' is missing");
      return fallback;
    }
    Handle a = checked(H5Aopen(file.get(), name, H5P_DEFAULT), H5Aclose, where, std::string("open attribute ") + name);
    T v{};
    ok(H5Aread(a.get(), type, &v), where, std::string("read attribute ") + name);
    return v;
  }

  // Reads a dataset of rank 1..3 into a flat buffer; dims returned. `cols` checks the trailing dimensions.
  template <class T> std::vector<T> data(const char* path, hid_t memtype, std::vector<hsize_t>& dims) const {
    if (!has(path)) bad(std::string("dataset '") + path + "' is missing");
    Handle d = checked(H5Dopen2(file.get(), path, H5P_DEFAULT), H5Dclose, where, std::string("open ") + path);
    Handle s = checked(H5Dget_space(d.get()), H5Sclose, where, "get a dataspace");
    const int rank = H5Sget_simple_extent_ndims(s.get());
    if (rank < 1 || rank > 3) bad(std::string("dataset '") + path + "' has an unexpected rank");
    dims.assign(static_cast<std::size_t>(rank), 0);
    H5Sget_simple_extent_dims(s.get(), dims.data(), nullptr);
    hsize_t total = 1;
    for (hsize_t x : dims) total *= x;
    std::vector<T> out(total * (H5Tget_size(memtype) / sizeof(T)));  // fixed strings: several T per element
    if (total > 0) ok(H5Dread(d.get(), memtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), where, std::string("read ") + path);
    if constexpr (std::is_floating_point_v<T>) {
      // A NaN or Inf in a float series is a corrupted or hand-edited file (the writer stores finite values only).
      for (std::size_t i = 0; i < out.size(); ++i)
        if (!std::isfinite(out[i]))
          bad(std::string("dataset '") + path + "' element " + std::to_string(i) + ": expected a finite number, got " +
              std::to_string(out[i]));
    }
    return out;
  }

  Eigen::VectorXd vec(const char* path, hsize_t expect_rows) const {
    std::vector<hsize_t> dims;
    auto v = data<double>(path, H5T_NATIVE_DOUBLE, dims);
    if (dims.size() != 1 || !rows_ok(dims[0], expect_rows))
      bad(std::string("dataset '") + path + "' has " + std::to_string(dims[0]) + " rows, expected " +
          std::to_string(expect_rows));
    return Eigen::Map<Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(expect_rows));
  }
  Eigen::MatrixXd mat(const char* path, hsize_t rows, hsize_t cols) const {
    std::vector<hsize_t> dims;
    auto v = data<double>(path, H5T_NATIVE_DOUBLE, dims);
    if (dims.size() != 2 || !rows_ok(dims[0], rows) || dims[1] != cols)
      bad(std::string("dataset '") + path + "' is not " + std::to_string(rows) + " x " + std::to_string(cols));
    return Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        v.data(), static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  }
};

// Opens `path` read-only for a Reader; a missing, foreign or unreadable file is an InputError naming it.
void open_for_reading(Reader& r, const std::filesystem::path& path) {
  quiet_hdf5();
  r.where = path.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(r.where + ": no such file");
  if (H5Fis_hdf5(r.where.c_str()) <= 0) throw InputError(r.where + ": not an HDF5 file");
  const hid_t f = H5Fopen(r.where.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) throw InputError(r.where + ": cannot be opened as an HDF5 file");
  r.file = Handle(f, H5Fclose);
}

}  // namespace

RunData read_run(const std::filesystem::path& path) {
  Reader r;
  open_for_reading(r, path);
  RunData out;
  if (!r.has_attr("format") || r.attr_string("format") != "pdma-run")
    r.bad("not a pdma run file (root attribute 'format' is not \"pdma-run\")");
  out.version = r.attr_num<int>("version", H5T_NATIVE_INT, 0);
  if (out.version != kRunFormatVersion)
    r.bad("run file version " + std::to_string(out.version) + " is not supported (expected " +
          std::to_string(kRunFormatVersion) + ")");
  RunMetadata& m = out.meta;
  m.case_name = r.attr_string("case");
  m.scenario_json = r.attr_string("scenario");
  m.seed = r.attr_num<std::uint64_t>("seed", H5T_NATIVE_UINT64, 0);
  m.policy = r.attr_string("policy");
  m.n_dg = r.attr_num<int>("n_dg", H5T_NATIVE_INT, 0);
  if (m.n_dg < 1) r.bad("attribute 'n_dg' must be >= 1");
  m.omega_ref = r.attr_num<double>("omega_ref", H5T_NATIVE_DOUBLE, 1.0);
  m.v_ref = r.attr_num<double>("V_ref", H5T_NATIVE_DOUBLE, 1.0);
  m.control_gain = r.attr_num<double>("control_gain", H5T_NATIVE_DOUBLE, 0.0);
  m.pinning_gain = r.attr_num<double>("pinning_gain", H5T_NATIVE_DOUBLE, 0.0);
  m.rho_star = r.attr_num<double>("rho_star", H5T_NATIVE_DOUBLE, 0.0);
  m.units = r.attr_string("units");
  if (r.has_attr("control_mode")) m.control_mode = r.attr_string("control_mode");
  if (r.has_attr("start")) m.start = r.attr_string("start");
  if (r.has_attr("model")) m.model = r.attr_string("model");
  out.complete = r.attr_num<int>("complete", H5T_NATIVE_INT, 0) == 1;
  out.status = r.has_attr("status") ? r.attr_string("status") : (out.complete ? "complete" : "running");
  r.lenient = !out.complete;
  if (r.has_attr("error")) out.error = r.attr_string("error");
  auto& s = out.stats;
  s.steps = r.attr_num<std::int64_t>("steps", H5T_NATIVE_INT64, 0, false);
  s.rhs_evals = r.attr_num<std::int64_t>("rhs_evals", H5T_NATIVE_INT64, 0, false);
  s.jac_evals = r.attr_num<std::int64_t>("jac_evals", H5T_NATIVE_INT64, 0, false);
  s.lin_setups = r.attr_num<std::int64_t>("lin_setups", H5T_NATIVE_INT64, 0, false);
  s.err_test_fails = r.attr_num<std::int64_t>("err_test_fails", H5T_NATIVE_INT64, 0, false);
  s.nonlin_iters = r.attr_num<std::int64_t>("nonlin_iters", H5T_NATIVE_INT64, 0, false);
  s.nonlin_conv_fails = r.attr_num<std::int64_t>("nonlin_conv_fails", H5T_NATIVE_INT64, 0, false);
  s.reinits = r.attr_num<std::int64_t>("reinits", H5T_NATIVE_INT64, 0, false);
  out.wall_time_s = r.attr_num<double>("wall_time_s", H5T_NATIVE_DOUBLE, 0.0, false);

  const hsize_t n = static_cast<hsize_t>(m.n_dg);
  std::vector<hsize_t> dims;
  {
    auto t = r.data<double>("time", H5T_NATIVE_DOUBLE, dims);
    out.time = Eigen::Map<Eigen::VectorXd>(t.data(), static_cast<Eigen::Index>(t.size()));
  }
  const hsize_t T = static_cast<hsize_t>(out.time.size());
  m.mp = r.vec("dg/mp", n);
  m.nq = r.vec("dg/nq", n);
  out.omega = r.mat("dg/omega", T, n);
  out.v = r.mat("dg/V", T, n);
  out.p = r.mat("dg/P", T, n);
  out.q = r.mat("dg/Q", T, n);
  out.omega_nl = r.mat("dg/omega_nl", T, n);
  out.v_nl = r.mat("dg/V_nl", T, n);
  if (r.has("nodes/ids")) {
    auto ids = r.data<std::int32_t>("nodes/ids", H5T_NATIVE_INT32, dims);
    m.node_ids.assign(ids.begin(), ids.end());
    out.node_v = r.mat("nodes/V", T, ids.size());
  }
  {
    auto pin = r.data<std::uint8_t>("pinning/pinned", H5T_NATIVE_UINT8, dims);
    if (dims.size() != 2 || !r.rows_ok(dims[0], T) || dims[1] != n) r.bad("dataset 'pinning/pinned' has the wrong shape");
    out.pinned = Eigen::Map<Eigen::Matrix<std::uint8_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        pin.data(), static_cast<Eigen::Index>(T), static_cast<Eigen::Index>(n));
  }
  out.rate = r.vec("pinning/rate", T);
  out.lambda_min = r.vec("pinning/lambda_min", T);
  {
    auto ct = r.data<double>("comm/time", H5T_NATIVE_DOUBLE, dims);
    const hsize_t K = ct.size();
    auto adj = r.data<std::uint8_t>("comm/adjacency", H5T_NATIVE_UINT8, dims);
    if (dims.size() != 3 || !r.rows_ok(dims[0], K) || dims[1] != n || dims[2] != n) r.bad("dataset 'comm/adjacency' has the wrong shape");
    auto act = r.data<std::uint8_t>("comm/active", H5T_NATIVE_UINT8, dims);
    if (dims.size() != 2 || !r.rows_ok(dims[0], K) || dims[1] != n) r.bad("dataset 'comm/active' has the wrong shape");
    for (hsize_t k = 0; k < K; ++k) {
      out.graph_time.push_back(ct[k]);
      pinning::Graph g(m.n_dg);
      std::vector<bool> a(n);
      for (hsize_t i = 0; i < n; ++i) {
        a[i] = act[k * n + i] != 0;
        for (hsize_t j = i + 1; j < n; ++j)
          if (adj[(k * n + i) * n + j]) g.add_edge(static_cast<int>(i), static_cast<int>(j));
      }
      out.graphs.push_back(std::move(g));
      out.graph_active.push_back(std::move(a));
    }
  }
  {
    auto dt = r.data<double>("decisions/time", H5T_NATIVE_DOUBLE, dims);
    const hsize_t D = dt.size();
    const Eigen::VectorXd de = r.vec("decisions/effective_time", D), dr = r.vec("decisions/rate", D),
                          dl = r.vec("decisions/lambda_min", D), dlat = r.vec("decisions/latency_us", D);
    auto df = r.data<std::uint8_t>("decisions/feasible", H5T_NATIVE_UINT8, dims);
    auto dn = r.data<std::int32_t>("decisions/n_links", H5T_NATIVE_INT32, dims);
    auto ds = r.data<std::uint8_t>("decisions/set", H5T_NATIVE_UINT8, dims);
    if (!r.rows_ok(df.size(), D) || !r.rows_ok(dn.size(), D) || !r.rows_ok(ds.size(), D * n)) r.bad("the datasets of 'decisions' differ in length");
    Handle pt = checked(H5Tcopy(H5T_C_S1), H5Tclose, r.where, "copy a string type");
    H5Tset_size(pt.get(), kPolicyChars);
    H5Tset_strpad(pt.get(), H5T_STR_NULLPAD);
    auto dp = r.data<char>("decisions/policy", pt.get(), dims);
    if (!r.rows_ok(dp.size(), D * kPolicyChars)) r.bad("dataset 'decisions/policy' has the wrong length");
    for (hsize_t k = 0; k < D; ++k) {
      Decision d;
      d.time = dt[k];
      d.effective_time = de[k];
      d.rate = dr[k];
      d.lambda_min = dl[k];
      d.latency_us = dlat[k];
      d.feasible = df[k] != 0;
      d.n_links = dn[k];
      for (hsize_t i = 0; i < n; ++i)
        if (ds[k * n + i]) d.set.push_back(static_cast<int>(i));
      std::string pol(dp.data() + k * kPolicyChars, kPolicyChars);
      pol.resize(std::strlen(pol.c_str()));
      try {
        d.policy = parse_policy_kind(pol);
      } catch (const InputError&) {
        r.bad("dataset 'decisions/policy' row " + std::to_string(k) + ": unknown policy '" + pol + "'");
      }
      out.decisions.push_back(std::move(d));
    }
  }
  return out;
}

StateSnapshot read_state(const std::filesystem::path& path) {
  Reader r;
  open_for_reading(r, path);
  if (!r.has("state/x") || !r.has("state/names"))
    r.bad("no state stored (expected the datasets state/x and state/names, as a pdma run file has)");
  StateSnapshot out;
  std::vector<hsize_t> dims;
  auto x = r.data<double>("state/x", H5T_NATIVE_DOUBLE, dims);
  if (dims.size() != 1) r.bad("dataset 'state/x' must be 1-D");
  out.x = Eigen::Map<Eigen::VectorXd>(x.data(), static_cast<Eigen::Index>(x.size()));
  {
    Handle d = checked(H5Dopen2(r.file.get(), "state/names", H5P_DEFAULT), H5Dclose, r.where, "open state/names");
    Handle t = checked(H5Dget_type(d.get()), H5Tclose, r.where, "get a dataset type");
    if (H5Tget_class(t.get()) != H5T_STRING || H5Tis_variable_str(t.get()) > 0)
      r.bad("dataset 'state/names' is not of fixed-length strings");
    const std::size_t len = H5Tget_size(t.get());
    auto buf = r.data<char>("state/names", t.get(), dims);
    if (dims.size() != 1 || dims[0] != static_cast<hsize_t>(out.x.size()))
      r.bad("dataset 'state/names' needs one name per entry of state/x");
    for (hsize_t i = 0; i < dims[0]; ++i) {
      std::string name(buf.data() + i * len, len);
      name.resize(std::strlen(name.c_str()));
      out.names.push_back(std::move(name));
    }
  }
  Handle g = checked(H5Gopen2(r.file.get(), "state", H5P_DEFAULT), H5Gclose, r.where, "open group state");
  if (H5Aexists(g.get(), "time") > 0) {
    Handle a = checked(H5Aopen(g.get(), "time", H5P_DEFAULT), H5Aclose, r.where, "open attribute state.time");
    ok(H5Aread(a.get(), H5T_NATIVE_DOUBLE, &out.time), r.where, "read attribute state.time");
  }
  if (!out.x.allFinite()) r.bad("dataset 'state/x' has a non-finite entry");
  return out;
}

void write_run_csv(const RunData& run, const std::filesystem::path& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError(path.string() + ": cannot be opened for writing");
  const int n = run.meta.n_dg;
  out << "time";
  const char* names[] = {"omega", "V", "P", "Q", "omega_nl", "V_nl"};
  for (const char* q : names)
    for (int i = 1; i <= n; ++i) out << ',' << q << "_DG" << i;
  for (int id : run.meta.node_ids) out << ",V_node" << id;
  out << ",rate,lambda_min";
  for (int i = 1; i <= n; ++i) out << ",pinned_DG" << i;
  out << '\n';
  const Eigen::MatrixXd* mats[] = {&run.omega, &run.v, &run.p, &run.q, &run.omega_nl, &run.v_nl};
  char buf[32];
  auto num = [&](double v) {
    std::snprintf(buf, sizeof buf, "%.12g", v);
    out << buf;
  };
  for (Eigen::Index t = 0; t < run.time.size(); ++t) {
    num(run.time[t]);
    for (const auto* m : mats)
      for (int i = 0; i < n; ++i) {
        out << ',';
        num((*m)(t, i));
      }
    for (Eigen::Index j = 0; j < run.node_v.cols(); ++j) {
      out << ',';
      num(run.node_v(t, j));
    }
    out << ',';
    num(run.rate[t]);
    out << ',';
    num(run.lambda_min[t]);
    for (int i = 0; i < n; ++i) out << ',' << static_cast<int>(run.pinned(t, i));
    out << '\n';
  }
  if (!out) throw std::runtime_error(path.string() + ": write failed");
}

}  // namespace pdma::simulation
