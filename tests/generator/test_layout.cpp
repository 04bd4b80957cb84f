// The file written by `pdma generate`, read back with the HDF5 C API only (not the reader), against the layout
// documented in docs/formats.md ("Dataset file (HDF5, format version 1)").
#include <gtest/gtest.h>

#include <hdf5.h>

#include <string>
#include <vector>

#include "pdma/datafile/dataset.hpp"
#include "pdma/pinning/graph.hpp"
#include "test_support.hpp"

namespace {

struct H {
  hid_t id;
  herr_t (*close)(hid_t);
  ~H() {
    if (id >= 0) close(id);
  }
};

std::string attr_string(hid_t root, const char* name) {
  H a{H5Aopen(root, name, H5P_DEFAULT), H5Aclose};
  EXPECT_GE(a.id, 0) << name;
  H t{H5Aget_type(a.id), H5Tclose};
  EXPECT_EQ(H5Tget_class(t.id), H5T_STRING) << name;
  EXPECT_GT(H5Tis_variable_str(t.id), 0) << name << " should be a variable-length string (h5py gives str)";
  char* s = nullptr;
  H mem{H5Tcopy(H5T_C_S1), H5Tclose};
  H5Tset_size(mem.id, H5T_VARIABLE);
  H5Tset_cset(mem.id, H5T_CSET_UTF8);
  EXPECT_GE(H5Aread(a.id, mem.id, &s), 0);
  std::string out = s ? s : "";
  H sp{H5Aget_space(a.id), H5Sclose};
  H5Dvlen_reclaim(mem.id, sp.id, H5P_DEFAULT, &s);
  return out;
}

template <class T>
T attr_num(hid_t root, const char* name, hid_t mem_type, hid_t expect_file_type) {
  H a{H5Aopen(root, name, H5P_DEFAULT), H5Aclose};
  EXPECT_GE(a.id, 0) << name;
  H t{H5Aget_type(a.id), H5Tclose};
  EXPECT_GT(H5Tequal(t.id, expect_file_type), 0) << name << " has an unexpected type";
  T v{};
  EXPECT_GE(H5Aread(a.id, mem_type, &v), 0) << name;
  return v;
}

template <class T>
std::vector<T> read_dataset(hid_t file, const char* name, hid_t file_type, int rank, hsize_t width,
                            hsize_t& rows) {
  H d{H5Dopen2(file, name, H5P_DEFAULT), H5Dclose};
  EXPECT_GE(d.id, 0) << name;
  H t{H5Dget_type(d.id), H5Tclose};
  EXPECT_GT(H5Tequal(t.id, file_type), 0) << name << " has an unexpected element type";
  H sp{H5Dget_space(d.id), H5Sclose};
  EXPECT_EQ(H5Sget_simple_extent_ndims(sp.id), rank) << name;
  hsize_t dims[2] = {0, 0}, maxdims[2] = {0, 0};
  H5Sget_simple_extent_dims(sp.id, dims, maxdims);
  EXPECT_EQ(maxdims[0], H5S_UNLIMITED) << name << " should be extendible";
  if (rank == 2) {
    EXPECT_EQ(dims[1], width) << name;
  }
  H dcpl{H5Dget_create_plist(d.id), H5Pclose};
  EXPECT_EQ(H5Pget_layout(dcpl.id), H5D_CHUNKED) << name;
  rows = dims[0];
  std::vector<T> v(static_cast<std::size_t>(dims[0] * width));
  EXPECT_GE(H5Dread(d.id, file_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0) << name;
  return v;
}

TEST(DatasetLayout, ReadBackWithTheHdf5CApi) {
  const auto dir = pdma::test::scratch("layout");
  const auto cfg = pdma::test::write_json(dir / "c.json", pdma::test::small_config(8, 30, 4, 17));
  const auto r = pdma::test::run_pdma("generate --quiet --config " + pdma::test::q(cfg) + " --out " +
                                      pdma::test::q(dir / "d.h5"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string printed_hash = pdma::test::summary_hash(r.output);

  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  H f{H5Fopen((dir / "d.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose};
  ASSERT_GE(f.id, 0);
  H root{H5Gopen2(f.id, "/", H5P_DEFAULT), H5Gclose};
  EXPECT_EQ(attr_string(root.id, "format"), "pinning-dataset");
  EXPECT_EQ(attr_num<int>(root.id, "format_version", H5T_NATIVE_INT, H5T_STD_I32LE), 1);
  EXPECT_EQ(attr_num<int>(root.id, "n_agents", H5T_NATIVE_INT, H5T_STD_I32LE), 8);
  EXPECT_EQ(attr_string(root.id, "topology_model"), "watts_strogatz");
  EXPECT_EQ(attr_num<int>(root.id, "ws_k", H5T_NATIVE_INT, H5T_STD_I32LE), 4);
  EXPECT_DOUBLE_EQ(attr_num<double>(root.id, "ws_p", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE), 0.2);
  EXPECT_DOUBLE_EQ(attr_num<double>(root.id, "control_gain", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE), 30.0);
  EXPECT_DOUBLE_EQ(attr_num<double>(root.id, "pinning_gain", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE), 1.0);
  EXPECT_DOUBLE_EQ(attr_num<double>(root.id, "rho_star", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE), 10.0);
  EXPECT_EQ(attr_num<unsigned long long>(root.id, "seed", H5T_NATIVE_ULLONG, H5T_STD_U64LE), 17u);
  EXPECT_EQ(attr_num<long long>(root.id, "n_topologies", H5T_NATIVE_LLONG, H5T_STD_I64LE), 30);
  EXPECT_EQ(attr_num<unsigned char>(root.id, "complete", H5T_NATIVE_UCHAR, H5T_STD_U8LE), 1);
  EXPECT_EQ(attr_num<unsigned char>(root.id, "include_disconnected", H5T_NATIVE_UCHAR, H5T_STD_U8LE), 1);
  EXPECT_EQ(attr_num<unsigned char>(root.id, "dedupe", H5T_NATIVE_UCHAR, H5T_STD_U8LE), 0);
  EXPECT_EQ(attr_string(root.id, "labeler"), "exact");
  const std::string created = attr_string(root.id, "created_utc");
  ASSERT_EQ(created.size(), 20u) << created;
  EXPECT_EQ(created[4], '-');
  EXPECT_EQ(created[10], 'T');
  EXPECT_EQ(created[19], 'Z');
  EXPECT_FALSE(attr_string(root.id, "pdma_version").empty());
  const auto config = nlohmann::json::parse(attr_string(root.id, "config"));
  EXPECT_EQ(config.at("n_agents"), 8);
  EXPECT_EQ(config.at("seed"), 17);
  EXPECT_EQ(config.at("topology").at("k"), 4);
  EXPECT_EQ(H5Aexists(root.id, "shard_first_topology"), 0) << "a merged file is not a shard";

  hsize_t s0 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0, s5 = 0, s6 = 0;
  const auto lap = read_dataset<float>(f.id, "laplacian", H5T_IEEE_F32LE, 2, 36, s0);
  const auto pin = read_dataset<std::uint8_t>(f.id, "pinning", H5T_STD_U8LE, 2, 8, s1);
  const auto rate = read_dataset<double>(f.id, "rate", H5T_IEEE_F64LE, 1, 1, s2);
  const auto card = read_dataset<std::uint8_t>(f.id, "cardinality", H5T_STD_U8LE, 1, 1, s3);
  const auto opt = read_dataset<std::uint8_t>(f.id, "optimal", H5T_STD_U8LE, 1, 1, s4);
  const auto topo = read_dataset<std::uint32_t>(f.id, "topology_id", H5T_STD_U32LE, 1, 1, s5);
  const auto removed = read_dataset<std::uint16_t>(f.id, "removed_links", H5T_STD_U16LE, 1, 1, s6);
  ASSERT_GT(s0, 30u);
  for (hsize_t s : {s1, s2, s3, s4, s5, s6}) ASSERT_EQ(s, s0);

  // Row semantics: a valid Laplacian, pins summing to the cardinality, rates >= rho*, paths ordered.
  for (hsize_t i = 0; i < s0; ++i) {
    std::vector<double> v(lap.begin() + static_cast<std::ptrdiff_t>(i * 36),
                          lap.begin() + static_cast<std::ptrdiff_t>((i + 1) * 36));
    const pdma::pinning::Graph g = pdma::pinning::graph_from_laplacian_vector(v.data(), v.size());
    int pins = 0;
    for (int a = 0; a < 8; ++a) pins += pin[i * 8 + a];
    EXPECT_EQ(pins, card[i]);
    EXPECT_EQ(opt[i], 1);
    EXPECT_GE(rate[i], 10.0 * (1 - 1e-12));
    if (i > 0 && topo[i] == topo[i - 1]) {
      EXPECT_EQ(removed[i], removed[i - 1] + 1);
    }
    if (i > 0 && topo[i] != topo[i - 1]) {
      EXPECT_EQ(topo[i], topo[i - 1] + 1);
    }
    if (removed[i] == 0) {
      EXPECT_TRUE(g.is_connected());
    }
  }
  EXPECT_EQ(topo.front(), 0u);
  EXPECT_EQ(topo.back(), 29u);

  // The content hash, assembled here from the raw little-endian bytes in the documented order.
  pdma::dataset::Sha256 sha;
  sha.update(lap.data(), lap.size() * 4);
  sha.update(pin.data(), pin.size());
  sha.update(rate.data(), rate.size() * 8);
  sha.update(card.data(), card.size());
  sha.update(opt.data(), opt.size());
  sha.update(topo.data(), topo.size() * 4);
  sha.update(removed.data(), removed.size() * 2);
  EXPECT_EQ(sha.hex(), printed_hash);
}

}  // namespace
