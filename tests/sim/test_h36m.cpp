// SPDX-License-Identifier: Apache-2.0
#include "data_path.hpp"
#include "takens/sim/h36m.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace {

TEST(H36m, ActionNameIsTheFileNameUpToSpaceOrDot) {
  EXPECT_EQ(takens::sim::h36m_action("/x/Walking 1.h5"), "Walking");
  EXPECT_EQ(takens::sim::h36m_action("Walking.h5"), "Walking");
  EXPECT_EQ(takens::sim::h36m_action("SittingDown 1.h5"), "SittingDown");
}

TEST(H36m, MissingAndCorruptFilesGiveOneLineErrors) {
  EXPECT_THROW(takens::sim::read_h36m("/nonexistent/x.h5"), takens::sim::Failure);
  const auto tmp = std::filesystem::temp_directory_path() / "takens_not_hdf5.h5";
  std::ofstream(tmp) << "this is not HDF5\n";
  try {
    takens::sim::read_h36m(tmp);
    FAIL() << "no error";
  } catch (const takens::sim::Failure& e) {
    EXPECT_NE(std::string(e.what()).find("not an HDF5 file"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
  std::filesystem::remove(tmp);
}

TEST(H36m, SiteSets) {
  using takens::sim::SiteSet;
  EXPECT_EQ(takens::sim::site_names(SiteSet::kM1).size(), 1u);
  EXPECT_EQ(takens::sim::site_names(SiteSet::kM5).size(), 5u);
  EXPECT_EQ(takens::sim::site_names(SiteSet::kM17).size(), 17u);
  EXPECT_EQ(takens::sim::parse_site_set("m5"), SiteSet::kM5);
  EXPECT_THROW(takens::sim::parse_site_set("M6"), takens::sim::Failure);
}

TEST(H36mRealData, ReadsWalkingAsSeventeenJointsInMillimetres) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  const auto m = takens::sim::read_h36m(takens::test::shared_data() / "h36m/S5/Walking.h5");
  EXPECT_EQ(m.positions.rows(), 51);
  EXPECT_EQ(m.frames(), 2521);
  EXPECT_EQ(m.unit, "mm");
  EXPECT_DOUBLE_EQ(m.rate_hz, 50.0);
  // The head is above the feet (z up), by more than a metre.
  const int head = m.joint_index("Head"), foot = m.joint_index("RightFoot");
  EXPECT_GT(m.positions(3 * head + 2, 0) - m.positions(3 * foot + 2, 0), 1000.0);
  const auto m5 = takens::sim::select(m, takens::sim::site_names(takens::sim::SiteSet::kM5));
  EXPECT_EQ(m5.positions.rows(), 15);
  EXPECT_EQ(m5.positions.row(0), m.positions.row(3 * m.joint_index("RightHand")));
}

TEST(H36mRealData, RowsReadIntoOneReusedBufferAreTheMotionTransposed) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  const auto dir = takens::test::shared_data() / "h36m/S5";
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  takens::sim::RowBuffer rows;
  const double* first = nullptr;
  // A long take, a shorter one into the same memory, the long one again.
  for (const char* name : {"Walking 1.h5", "Walking.h5", "Walking 1.h5"}) {
    const std::size_t n = takens::sim::read_h36m_rows(dir / name, rows);
    if (!first) first = rows.data();
    const auto m = takens::sim::read_h36m(dir / name);
    ASSERT_EQ(static_cast<Eigen::Index>(n), m.frames()) << name;
    ASSERT_EQ(rows.size(), 51 * n) << name;
    EXPECT_EQ(rows.data(), first) << name << ": the buffer was not reused";
    const Eigen::Map<const RowMajor> r(rows.data(), 51, static_cast<Eigen::Index>(n));
    EXPECT_TRUE(r == m.positions) << name;  // bit for bit
  }
  EXPECT_THROW(takens::sim::read_h36m_rows("/nonexistent/x.h5", rows), takens::sim::Failure);
}

}  // namespace

#include <hdf5.h>

namespace {

// Writes an HDF5 file holding one float64 dataset `name` of shape rows x cols.
// `poke`: one value at (poke_row, poke_col), the rest 1.0.
void write_h5(const std::filesystem::path& file, const char* name, hsize_t rows, hsize_t cols,
              double poke = 1.0, hsize_t poke_row = 0, hsize_t poke_col = 0) {
  const hid_t f = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  const hsize_t dims[2] = {rows, cols};
  const hid_t space = H5Screate_simple(2, dims, nullptr);
  const hid_t ds =
      H5Dcreate2(f, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  std::vector<double> zeros(rows * cols, 1.0);
  zeros[poke_row * cols + poke_col] = poke;
  H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, zeros.data());
  H5Dclose(ds);
  H5Sclose(space);
  H5Fclose(f);
}

std::string error_of(const std::filesystem::path& file) {
  try {
    takens::sim::read_h36m(file);
  } catch (const takens::sim::Failure& e) {
    return e.what();
  }
  return "";
}

TEST(H36m, MissingDatasetAndWrongShapeAreNamed) {
  const auto dir = std::filesystem::path(testing::TempDir());
  write_h5(dir / "takens_no_dataset.h5", "positions", 96, 10);
  EXPECT_NE(error_of(dir / "takens_no_dataset.h5").find("no dataset '3D_positions'"),
            std::string::npos);
  write_h5(dir / "takens_bad_shape.h5", "3D_positions", 51, 10);
  const std::string e = error_of(dir / "takens_bad_shape.h5");
  EXPECT_NE(e.find("shape (51, 10), expected (96, frames)"), std::string::npos) << e;
  write_h5(dir / "takens_good_shape.h5", "3D_positions", 96, 12);
  const auto m = takens::sim::read_h36m(dir / "takens_good_shape.h5");
  EXPECT_EQ(m.frames(), 12);
  EXPECT_EQ(m.positions.rows(), 51);
}

// A position of 1e308 mm would make every score NaN: an error naming the file and the frame.
TEST(H36m, APositionNoBodyReachesIsAnErrorNamingTheFrame) {
  const auto dir = std::filesystem::path(testing::TempDir());
  write_h5(dir / "takens_huge.h5", "3D_positions", 96, 12, 1e308, 0, 7);
  const std::string e = error_of(dir / "takens_huge.h5");
  EXPECT_NE(e.find("takens_huge.h5: frame 7, joint "), std::string::npos) << e;
  EXPECT_NE(e.find("mm is beyond +-100000000 mm"), std::string::npos) << e;
  write_h5(dir / "takens_far.h5", "3D_positions", 96, 12, 9e7, 0, 7);  // 90 km: still read
  EXPECT_EQ(error_of(dir / "takens_far.h5"), "");
}

}  // namespace
