// Writes the HDF5 part of pdma's malformed-input corpus (tests/data/bad/dataset-h5/, tests/data/bad/run-h5/):
//   pdma_make_bad_h5 SOURCE_DIR OUT_DIR     (tests/data/bad/make_h5.sh runs it; the files are committed)
// A valid dataset (generator config tests/data/bad/good/dataset-n4.json, 12 samples, N = 4) and a valid run file
// (2 DGs, 5 samples) are written first (tests/data/bad/good/dataset-n4.h5, run-2dg.h5; the corpus test uses them
// as the valid other input of a command), each then copied with one defect: truncated, wrong dtype or shape, missing
// attribute or dataset, NaN/Inf in a float column, a foreign or non-HDF5 file. Object times are not tracked and
// created_utc is fixed, so the files depend only on this program and the HDF5 library.
#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "pdma/datafile/dataset.hpp"
#include "pdma/generator/config.hpp"
#include "pdma/generator/generate.hpp"
#include "pdma/simulation/run_file.hpp"

namespace fs = std::filesystem;
namespace ds = pdma::dataset;
namespace sim = pdma::simulation;

namespace {

[[noreturn]] void die(const std::string& what) {
  std::cerr << "pdma_make_bad_h5: " << what << "\n";
  std::exit(1);
}
void check(herr_t rc, const char* what) {
  if (rc < 0) die(what);
}
hid_t checked(hid_t id, const char* what) {
  if (id < 0) die(what);
  return id;
}

/// Copies `from` to `to` and opens the copy read-write.
hid_t copy_open(const fs::path& from, const fs::path& to) {
  fs::copy_file(from, to, fs::copy_options::overwrite_existing);
  return checked(H5Fopen(to.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), "H5Fopen");
}
void close_file(hid_t f) { check(H5Fclose(f), "H5Fclose"); }

void set_attr_string(hid_t obj, const char* name, const std::string& value) {
  if (H5Aexists(obj, name) > 0) check(H5Adelete(obj, name), "H5Adelete");
  const hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  const hid_t s = H5Screate(H5S_SCALAR);
  const hid_t a = checked(H5Acreate2(obj, name, t, s, H5P_DEFAULT, H5P_DEFAULT), "H5Acreate2");
  const char* p = value.c_str();
  check(H5Awrite(a, t, &p), "H5Awrite");
  H5Aclose(a);
  H5Sclose(s);
  H5Tclose(t);
}
template <class T> void set_attr_scalar(hid_t obj, const char* name, hid_t type, T value) {
  if (H5Aexists(obj, name) > 0) check(H5Adelete(obj, name), "H5Adelete");
  const hid_t s = H5Screate(H5S_SCALAR);
  const hid_t a = checked(H5Acreate2(obj, name, type, s, H5P_DEFAULT, H5P_DEFAULT), "H5Acreate2");
  check(H5Awrite(a, type, &value), "H5Awrite");
  H5Aclose(a);
  H5Sclose(s);
}

/// Replaces dataset `name` by a contiguous one of the given file type and dims, filled from `data` (memory type
/// double, converted by HDF5).
void replace_dataset(hid_t f, const char* name, hid_t file_type, const std::vector<hsize_t>& dims,
                     const std::vector<double>& data) {
  if (H5Lexists(f, name, H5P_DEFAULT) > 0) check(H5Ldelete(f, name, H5P_DEFAULT), "H5Ldelete");
  const hid_t s = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_obj_track_times(dcpl, 0);
  const hid_t d = checked(H5Dcreate2(f, name, file_type, s, lcpl, dcpl, H5P_DEFAULT), "H5Dcreate2");
  if (!data.empty()) check(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), "H5Dwrite");
  H5Dclose(d);
  H5Pclose(dcpl);
  H5Pclose(lcpl);
  H5Sclose(s);
}

/// Reads a whole numeric dataset as doubles, with its dims.
std::vector<double> read_all(hid_t f, const char* name, std::vector<hsize_t>& dims) {
  const hid_t d = checked(H5Dopen2(f, name, H5P_DEFAULT), name);
  const hid_t s = H5Dget_space(d);
  dims.assign(static_cast<std::size_t>(H5Sget_simple_extent_ndims(s)), 0);
  H5Sget_simple_extent_dims(s, dims.data(), nullptr);
  hsize_t n = 1;
  for (hsize_t x : dims) n *= x;
  std::vector<double> v(n);
  check(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "H5Dread");
  H5Sclose(s);
  H5Dclose(d);
  return v;
}

/// Overwrites element `index` (row-major) of a numeric dataset with `value` (e.g. NaN).
void poke(hid_t f, const char* name, hsize_t index, double value) {
  std::vector<hsize_t> dims;
  std::vector<double> v = read_all(f, name, dims);
  v.at(index) = value;
  const hid_t d = checked(H5Dopen2(f, name, H5P_DEFAULT), name);
  check(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "H5Dwrite");
  H5Dclose(d);
}

void truncate_copy(const fs::path& from, const fs::path& to, double share) {
  std::ifstream in(from, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  bytes.resize(static_cast<std::size_t>(static_cast<double>(bytes.size()) * share));
  std::ofstream(to, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}
void write_text(const fs::path& to, const std::string& text) { std::ofstream(to, std::ios::binary) << text; }

/// The valid dataset: generated from the corpus's good config, rewritten with small chunks (a few kB).
fs::path make_good_dataset(const fs::path& src, const fs::path& work) {
  pdma::generator::RunOptions o;
  o.out = work / "generated.h5";
  o.threads = 1;
  o.force = true;
  pdma::generator::run_generation(pdma::generator::read_config_file(src / "tests/data/bad/good/dataset-n4.json"), o);
  const ds::DatasetReader r(o.out);
  ds::Attributes a = r.attributes();
  a.created_utc = "2026-12-13T00:00:00Z";
  const ds::Rows rows = r.read(0, r.n_samples());
  const fs::path good = work / ".." / "good" / "dataset-n4.h5";
  ds::DatasetWriter w(good, a, 16);
  w.append(rows);
  w.set_complete();
  w.close();
  return good;
}

/// The valid run file: 2 DGs, 5 samples, one communication stage, one decision.
fs::path make_good_run(const fs::path& work) {
  sim::RunMetadata m;
  m.case_name = "corpus";
  m.scenario_json = R"({"duration":0.004,"events":[],"name":"corpus"})";
  m.seed = 1;
  m.policy = "exact";
  m.n_dg = 2;
  m.mp = Eigen::VectorXd::Constant(2, 0.003);
  m.nq = Eigen::VectorXd::Constant(2, 0.001);
  const fs::path good = work / ".." / "good" / "run-2dg.h5";
  sim::RunWriter w(good, m);
  pdma::pinning::Graph g(2);
  g.add_edge(0, 1);
  w.record_graph(0.0, g);
  sim::Decision d;
  d.set = {0};
  d.lambda_min = 0.38;
  d.rate = 11.4;
  d.feasible = true;
  d.n_links = 1;
  w.record_decision(d);
  for (int k = 0; k < 5; ++k) {
    sim::RunSample s;
    s.time = 0.001 * k;
    s.omega = s.v = Eigen::VectorXd::Constant(2, 1.0 - 1e-3 * k);
    s.p = s.q = Eigen::VectorXd::Constant(2, 0.5);
    s.omega_nl = s.v_nl = Eigen::VectorXd::Constant(2, 1.01);
    s.pinned = {1, 0};
    s.rate = 11.4;
    s.lambda_min = 0.38;
    w.append(s);
  }
  w.finish({}, 0.0);
  // RunWriter's chunks are sized for long runs (~850 kB for 5 samples): repacked contiguous (h5repack, hdf5-tools),
  // which read_run reads the same way, to keep the corpus small.
  const fs::path big = work / "run-chunked.h5";
  fs::rename(good, big);
  const std::string cmd = "h5repack -l CONTI '" + big.string() + "' '" + good.string() + "'";
  if (std::system(cmd.c_str()) != 0) die("h5repack failed: " + cmd);
  return good;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) die("usage: pdma_make_bad_h5 SOURCE_DIR OUT_DIR");
  const fs::path src = argv[1], out = argv[2];
  const fs::path work = out / ".work";
  fs::create_directories(work);
  fs::create_directories(out / "dataset-h5");
  fs::create_directories(out / "run-h5");
  fs::create_directories(out / "good");
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();

  const fs::path gd = make_good_dataset(src, work);
  const fs::path D = out / "dataset-h5";
  truncate_copy(gd, D / "truncated.h5", 0.6);
  write_text(D / "not_hdf5.h5", "laplacian,pinning,rate\n2,-1,30.0\n");
  write_text(D / "empty.h5", "");
  {
    const hid_t f = checked(H5Fcreate((D / "foreign.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "H5Fcreate");
    replace_dataset(f, "temperature", H5T_IEEE_F64LE, {4}, {20.5, 21.0, 21.5, 22.0});
    set_attr_string(f, "title", "weather station");
    close_file(f);
  }
  hid_t f;
  f = copy_open(gd, D / "format_wrong.h5"); set_attr_string(f, "format", "pdma-run"); close_file(f);
  f = copy_open(gd, D / "format_version_9.h5"); set_attr_scalar(f, "format_version", H5T_STD_I32LE, 9); close_file(f);
  f = copy_open(gd, D / "no_n_agents.h5"); check(H5Adelete(f, "n_agents"), "H5Adelete"); close_file(f);
  f = copy_open(gd, D / "n_agents_string.h5"); set_attr_string(f, "n_agents", "four"); close_file(f);
  f = copy_open(gd, D / "n_agents_huge.h5"); set_attr_scalar(f, "n_agents", H5T_STD_I32LE, 100000); close_file(f);
  f = copy_open(gd, D / "no_rate.h5"); check(H5Ldelete(f, "rate", H5P_DEFAULT), "H5Ldelete"); close_file(f);
  {
    std::vector<hsize_t> dims;
    f = copy_open(gd, D / "laplacian_wrong_shape.h5");
    std::vector<double> v = read_all(f, "laplacian", dims);
    const hsize_t S = dims[0], M = dims[1];
    std::vector<double> w(S * (M + 1), 0.0);
    for (hsize_t i = 0; i < S; ++i)
      for (hsize_t j = 0; j < M; ++j) w[i * (M + 1) + j] = v[i * M + j];
    replace_dataset(f, "laplacian", H5T_IEEE_F32LE, {S, M + 1}, w);
    close_file(f);
    f = copy_open(gd, D / "laplacian_1d.h5");
    replace_dataset(f, "laplacian", H5T_IEEE_F32LE, {S * M}, v);
    close_file(f);
    f = copy_open(gd, D / "laplacian_string_dtype.h5");
    if (H5Ldelete(f, "laplacian", H5P_DEFAULT) < 0) die("H5Ldelete");
    {
      const hid_t t = H5Tcopy(H5T_C_S1);
      H5Tset_size(t, 8);
      const hsize_t d2[2] = {S, M};
      const hid_t s = H5Screate_simple(2, d2, nullptr);
      const hid_t d = checked(H5Dcreate2(f, "laplacian", t, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "H5Dcreate2");
      std::vector<char> text(S * M * 8, 'x');
      check(H5Dwrite(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, text.data()), "H5Dwrite");
      H5Dclose(d);
      H5Sclose(s);
      H5Tclose(t);
    }
    close_file(f);
    f = copy_open(gd, D / "rate_short.h5");
    std::vector<double> rate = read_all(f, "rate", dims);
    rate.pop_back();
    replace_dataset(f, "rate", H5T_IEEE_F64LE, {S - 1}, rate);
    close_file(f);
  }
  f = copy_open(gd, D / "rate_nan.h5"); poke(f, "rate", 3, nan); close_file(f);
  f = copy_open(gd, D / "laplacian_inf.h5"); poke(f, "laplacian", 12, inf); close_file(f);
  f = copy_open(gd, D / "ws_p_nan.h5"); set_attr_scalar(f, "ws_p", H5T_IEEE_F64LE, nan); close_file(f);
  f = copy_open(gd, D / "rho_star_inf.h5"); set_attr_scalar(f, "rho_star", H5T_IEEE_F64LE, inf); close_file(f);

  const fs::path gr = make_good_run(work);
  const fs::path R = out / "run-h5";
  truncate_copy(gr, R / "truncated.h5", 0.5);
  write_text(R / "not_hdf5.h5", std::string("\x89PNG\r\n\x1a\n", 8) + "not a run file");
  fs::copy_file(gd, R / "dataset_file.h5", fs::copy_options::overwrite_existing);
  f = copy_open(gr, R / "no_time.h5"); check(H5Ldelete(f, "time", H5P_DEFAULT), "H5Ldelete"); close_file(f);
  f = copy_open(gr, R / "no_n_dg.h5"); check(H5Adelete(f, "n_dg"), "H5Adelete"); close_file(f);
  f = copy_open(gr, R / "version_2.h5"); set_attr_scalar(f, "version", H5T_STD_I32LE, 2); close_file(f);
  f = copy_open(gr, R / "n_dg_huge.h5"); set_attr_scalar(f, "n_dg", H5T_STD_I32LE, 1 << 30); close_file(f);
  f = copy_open(gr, R / "n_dg_negative.h5"); set_attr_scalar(f, "n_dg", H5T_STD_I32LE, -2); close_file(f);
  f = copy_open(gr, R / "time_nan.h5"); poke(f, "time", 2, nan); close_file(f);
  f = copy_open(gr, R / "omega_inf.h5"); poke(f, "dg/omega", 3, inf); close_file(f);
  {
    std::vector<hsize_t> dims;
    f = copy_open(gr, R / "omega_wrong_shape.h5");
    std::vector<double> v = read_all(f, "dg/omega", dims);
    v.resize(dims[0] * 3, 1.0);
    replace_dataset(f, "dg/omega", H5T_IEEE_F64LE, {dims[0], 3}, v);
    close_file(f);
    f = copy_open(gr, R / "adjacency_wrong_shape.h5");
    v = read_all(f, "comm/adjacency", dims);
    replace_dataset(f, "comm/adjacency", H5T_STD_U8LE, {dims[0], 4}, std::vector<double>(dims[0] * 4, 1.0));
    close_file(f);
  }
  fs::remove_all(work);
  std::cout << "pdma_make_bad_h5: wrote " << D << " and " << R << "\n";
  return 0;
}
