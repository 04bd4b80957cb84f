// File handling: bad, foreign and corrupted files give clear errors (exit 2, never a crash); complete files are
// protected; --resume refuses a different config; merge; check finds corrupted rows and labels.
#include <gtest/gtest.h>

#include <hdf5.h>

#include <fstream>
#include <string>
#include <vector>

#include "pdma/generator/generate.hpp"
#include "test_support.hpp"

namespace {

using namespace pdma;
namespace fs = std::filesystem;

/// Generates a small complete dataset once per test binary.
struct Fixture {
  fs::path dir, cfg, good;
  std::string hash;
  Fixture() {
    dir = test::scratch("files");
    cfg = test::write_json(dir / "c.json", test::small_config(8, 30, 10, 5));
    good = dir / "good.h5";
    const auto r = test::run_pdma("generate --quiet --config " + test::q(cfg) + " --out " + test::q(good));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    hash = test::summary_hash(r.output);
  }
};
const Fixture& fixture() {
  static const Fixture f;
  return f;
}

fs::path copy_of_good(const std::string& name) {
  const fs::path p = fixture().dir / name;
  fs::copy_file(fixture().good, p, fs::copy_options::overwrite_existing);
  return p;
}

/// Opens a copy read-write with the raw C API to damage it.
template <class F>
void edit(const fs::path& p, F&& f) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t file = H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  f(file);
  H5Fclose(file);
}

void write_u8_cell(hid_t file, const char* name, hsize_t row, hsize_t col, std::uint8_t v, int rank) {
  const hid_t d = H5Dopen2(file, name, H5P_DEFAULT);
  const hid_t sp = H5Dget_space(d);
  hsize_t start[2] = {row, col}, count[2] = {1, 1};
  H5Sselect_hyperslab(sp, H5S_SELECT_SET, start, nullptr, count, nullptr);
  const hid_t ms = H5Screate_simple(rank, count, nullptr);
  H5Dwrite(d, H5T_NATIVE_UINT8, ms, sp, H5P_DEFAULT, &v);
  H5Sclose(ms);
  H5Sclose(sp);
  H5Dclose(d);
}

/// `info`, `check` and `generate --resume` on `bad` all exit 2 naming the file and mentioning `what`.
void expect_clear_error(const fs::path& bad, const std::string& what, bool with_resume = true) {
  std::vector<std::string> cmds = {"dataset info " + test::q(bad), "dataset check " + test::q(bad)};
  if (with_resume)
    cmds.push_back("generate --quiet --resume --config " + test::q(fixture().cfg) + " --out " + test::q(bad));
  for (const auto& c : cmds) {
    const auto r = test::run_pdma(c);
    EXPECT_EQ(r.exit_code, 2) << c << "\n" << r.output;
    EXPECT_NE(r.output.find(bad.string()), std::string::npos) << c << "\n" << r.output;
    EXPECT_NE(r.output.find(what), std::string::npos) << c << "\n" << r.output;
  }
}

TEST(DatasetFiles, NonHdf5File) {
  const fs::path p = fixture().dir / "text.h5";
  std::ofstream(p) << "this is not HDF5\n";
  expect_clear_error(p, "not an HDF5 file");
}

// (generate --resume with nothing to resume starts a fresh run: that is what makes a retried command idempotent.)
TEST(DatasetFiles, MissingFile) { expect_clear_error(fixture().dir / "nope.h5", "no such file", false); }

TEST(DatasetFiles, TruncatedFile) {
  const fs::path p = copy_of_good("truncated.h5");
  fs::resize_file(p, fs::file_size(p) / 3);
  expect_clear_error(p, "");
}

TEST(DatasetFiles, ForeignHdf5File) {
  const fs::path p = fixture().dir / "foreign.h5";
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  hsize_t dims[1] = {4};
  const hid_t sp = H5Screate_simple(1, dims, nullptr);
  const hid_t d = H5Dcreate2(f, "temperature", H5T_IEEE_F64LE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Dclose(d);
  H5Sclose(sp);
  H5Fclose(f);
  expect_clear_error(p, "not a pdma dataset");
}

TEST(DatasetFiles, WrongFormatVersion) {
  const fs::path p = copy_of_good("v2.h5");
  edit(p, [](hid_t f) {
    const int v = 2;
    const hid_t a = H5Aopen(f, "format_version", H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_INT, &v);
    H5Aclose(a);
  });
  expect_clear_error(p, "format_version 2");
}

TEST(DatasetFiles, MissingAttributeAndDataset) {
  // Generator provenance is optional for reading (info, check: reported as unknown), required to resume.
  const fs::path a = copy_of_good("no-seed.h5");
  edit(a, [](hid_t f) { H5Adelete(f, "seed"); });
  const auto info = test::run_pdma("dataset info --json " + test::q(a));
  EXPECT_EQ(info.exit_code, 0) << info.output;
  EXPECT_NE(info.output.find("\"seed\":null"), std::string::npos) << info.output;
  EXPECT_EQ(test::run_pdma("dataset check " + test::q(a)).exit_code, 0);
  const auto resume = test::run_pdma("generate --quiet --resume --config " + test::q(fixture().cfg) + " --out " + test::q(a));
  EXPECT_EQ(resume.exit_code, 2) << resume.output;
  EXPECT_NE(resume.output.find("missing root attribute 'seed'"), std::string::npos) << resume.output;
  const fs::path d = copy_of_good("no-rate.h5");
  edit(d, [](hid_t f) { H5Ldelete(f, "rate", H5P_DEFAULT); });
  expect_clear_error(d, "'rate'");
}

TEST(DatasetFiles, CompleteFileIsProtected) {
  const auto& fx = fixture();
  const fs::path p = copy_of_good("protected.h5");
  const auto before = fs::last_write_time(p);
  auto r = test::run_pdma("generate --quiet --config " + test::q(fx.cfg) + " --out " + test::q(p));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--force"), std::string::npos) << r.output;
  EXPECT_EQ(fs::last_write_time(p), before);
  // --resume on a complete file of the same config: nothing to do.
  r = test::run_pdma("generate --quiet --resume --config " + test::q(fx.cfg) + " --out " + test::q(p));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("\"already_complete\":true"), std::string::npos) << r.output;
  EXPECT_EQ(test::summary_hash(r.output), fx.hash);
  // --resume with a different config is refused, naming the field.
  auto j = test::small_config(8, 30, 10, 6);
  const auto other = test::write_json(fx.dir / "other-seed.json", j);
  r = test::run_pdma("generate --quiet --resume --config " + test::q(other) + " --out " + test::q(p));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("'seed'"), std::string::npos) << r.output;
  // --force regenerates (same data).
  r = test::run_pdma("generate --quiet --force --config " + test::q(fx.cfg) + " --out " + test::q(p));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(test::summary_hash(r.output), fx.hash);
}

TEST(DatasetFiles, InfoAndCheckOnAGoodFile) {
  const auto& fx = fixture();
  auto r = test::run_pdma("dataset info --json " + test::q(fx.good));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j.at("topologies"), 30);
  EXPECT_EQ(j.at("content_hash"), fx.hash);
  std::int64_t hist = 0;
  for (const auto& [k, v] : j.at("cardinality_histogram").items()) hist += v.get<std::int64_t>();
  EXPECT_EQ(hist, j.at("samples").get<std::int64_t>());
  r = test::run_pdma("dataset check --sample 50 " + test::q(fx.good));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("50 labels re-derived, 0 mismatches"), std::string::npos) << r.output;
}

TEST(DatasetFiles, CheckFindsACorruptedLabelAndLaplacian) {
  const fs::path label = copy_of_good("bad-label.h5");
  const dataset::DatasetReader good(fixture().good);
  const auto rows = good.read(0, 1);
  // Pin every agent of row 0: still self-consistent (cardinality updated), but not optimal and the rate is wrong.
  edit(label, [&](hid_t f) {
    for (int a = 0; a < 8; ++a) write_u8_cell(f, "pinning", 0, static_cast<hsize_t>(a), 1, 2);
    write_u8_cell(f, "cardinality", 0, 0, 8, 1);
  });
  ASSERT_LT(rows.cardinality[0], 8);
  auto r = test::run_pdma("dataset check --sample 2000 " + test::q(label));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("row 0: label pins 8 agents"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("row 0: stored rate"), std::string::npos) << r.output;

  const fs::path lap = copy_of_good("bad-laplacian.h5");
  edit(lap, [](hid_t f) {
    const hid_t d = H5Dopen2(f, "laplacian", H5P_DEFAULT);
    const hid_t sp = H5Dget_space(d);
    hsize_t start[2] = {3, 1}, count[2] = {1, 1};
    H5Sselect_hyperslab(sp, H5S_SELECT_SET, start, nullptr, count, nullptr);
    const hid_t ms = H5Screate_simple(2, count, nullptr);
    const float v = 0.5f;
    H5Dwrite(d, H5T_NATIVE_FLOAT, ms, sp, H5P_DEFAULT, &v);
    H5Sclose(ms);
    H5Sclose(sp);
    H5Dclose(d);
  });
  r = test::run_pdma("dataset check --sample 0 " + test::q(lap));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("row 3: invalid Laplacian"), std::string::npos) << r.output;
}

TEST(DatasetMerge, ShardsMergeIntoTheCanonicalFile) {
  const auto& fx = fixture();
  const auto config = generator::read_config_file(fx.cfg);
  generator::ChunkGenerator gen(config);
  const std::pair<int, int> ranges[] = {{10, 15}, {0, 10}, {25, 5}};  // out of order on purpose
  std::vector<fs::path> shards;
  for (const auto& [first, count] : ranges) {
    dataset::Rows rows;
    gen.generate(first, count, rows, 2);
    dataset::Attributes a = config.attributes();
    a.shard_first_topology = first;
    a.shard_n_topologies = count;
    const fs::path p = fx.dir / ("shard-" + std::to_string(first) + ".h5");
    dataset::DatasetWriter w(p, a);
    w.append(rows);
    w.set_complete();
    w.close();
    shards.push_back(p);
  }
  const fs::path out = fx.dir / "merged.h5";
  fs::remove(out);
  // Topologies [25, 30) missing.
  auto r = test::run_pdma("dataset merge --out " + test::q(out) + " " + test::q(shards[0]) + " " + test::q(shards[1]));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("[25, 30) are in no input"), std::string::npos) << r.output;
  // Overlap.
  r = test::run_pdma("dataset merge --out " + test::q(out) + " " + test::q(shards[0]) + " " + test::q(shards[0]) +
                     " " + test::q(shards[1]) + " " + test::q(shards[2]));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("overlap"), std::string::npos) << r.output;
  // All three: the canonical file.
  r = test::run_pdma("dataset merge --out " + test::q(out) + " " + test::q(shards[0]) + " " + test::q(shards[1]) +
                     " " + test::q(shards[2]));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(test::summary_hash(r.output), fx.hash);
  EXPECT_TRUE(dataset::DatasetReader(out).complete());
  // A shard of another config is refused.
  r = test::run_pdma("dataset merge --force --out " + test::q(out) + " " + test::q(shards[0]) + " " + test::q(fx.good));
  EXPECT_EQ(r.exit_code, 2) << r.output;
}

}  // namespace
