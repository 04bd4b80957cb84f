// Distributed generation: `mpirun -np 2 pdma generate` gives the same data as one process.
#include <gtest/gtest.h>

#include <string>

#include "pdma/datafile/dataset.hpp"
#include "test_support.hpp"

namespace {

using namespace pdma;

TEST(Mpi, TwoRanksGiveTheSameDataAsOne) {
#ifndef PDMA_TEST_HAVE_MPI
  GTEST_SKIP() << "pdma was built without MPI (PDMA_WITH_MPI=OFF or MPI not found)";
#else
  if (test::run_command("command -v mpirun").exit_code != 0) GTEST_SKIP() << "mpirun not found on PATH";
  const auto dir = test::scratch("mpi");
  const auto cfg = test::write_json(dir / "c.json", test::small_config(8, 90, 8, 31));
  const auto one = test::run_pdma("generate --quiet --threads 1 --config " + test::q(cfg) + " --out " +
                                  test::q(dir / "one.h5"));
  ASSERT_EQ(one.exit_code, 0) << one.output;
  const std::string mpirun =
      "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 "
      "mpirun -np 2 --oversubscribe ";
  const auto two = test::run_command(mpirun + test::q(PDMA_EXE) + " generate --quiet --threads 1 --config " +
                                     test::q(cfg) + " --out " + test::q(dir / "two.h5"));
  ASSERT_EQ(two.exit_code, 0) << two.output;
  EXPECT_NE(two.output.find("\"ranks\":2"), std::string::npos) << two.output;
  EXPECT_EQ(test::summary_hash(one.output), test::summary_hash(two.output));
  EXPECT_EQ(dataset::DatasetReader(dir / "one.h5").content_hash(),
            dataset::DatasetReader(dir / "two.h5").content_hash());
  EXPECT_FALSE(std::filesystem::exists(dir / "two.h5.parts"));
#endif
}

}  // namespace
