#include "mpdm/common/data_files.h"

#include <unistd.h>
#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

namespace fs = std::filesystem;

class DataFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::path(::testing::TempDir()) / ("data_files_test_" + std::to_string(::getpid()));
    fs::create_directories(root_ / "env");
    fs::create_directories(root_ / "source");
  }
  void TearDown() override {
    unsetenv("MPDM_DATA_FILES_TEST_DIR");
    fs::remove_all(root_);
  }
  void Touch(const fs::path& file) { std::ofstream(file) << "x"; }
  fs::path root_;
};

TEST_F(DataFilesTest, EnvironmentThenSourceTreeThenInstalledLayout) {
  const fs::path exe = fs::read_symlink("/proc/self/exe");
  const fs::path installed = exe.parent_path().parent_path() / "share" / "vbin_mpdm" / "models";
  std::vector<fs::path> dirs =
      DataDirectories("MPDM_DATA_FILES_TEST_DIR", root_ / "source", "models");
  EXPECT_EQ(dirs, (std::vector<fs::path>{root_ / "source", installed}));

  setenv("MPDM_DATA_FILES_TEST_DIR", (root_ / "env").c_str(), 1);
  dirs = DataDirectories("MPDM_DATA_FILES_TEST_DIR", root_ / "source", "models");
  EXPECT_EQ(dirs, (std::vector<fs::path>{root_ / "env", root_ / "source", installed}));
  setenv("MPDM_DATA_FILES_TEST_DIR", "", 1);  // set but empty: as if unset
  EXPECT_EQ(DataDirectories("MPDM_DATA_FILES_TEST_DIR", root_ / "source", "models").size(), 2u);
  EXPECT_EQ(DataDirectories(nullptr, root_ / "source", "models").size(), 2u);
}

TEST_F(DataFilesTest, TheFirstExistingFileWins) {
  const std::vector<fs::path> dirs = {root_ / "env", root_ / "source", root_ / "missing"};
  EXPECT_EQ(FindDataFile(dirs, "a.bin"), std::nullopt);
  Touch(root_ / "source" / "a.bin");
  EXPECT_EQ(FindDataFile(dirs, "a.bin"), root_ / "source" / "a.bin");
  Touch(root_ / "env" / "a.bin");
  EXPECT_EQ(FindDataFile(dirs, "a.bin"), root_ / "env" / "a.bin");
  fs::create_directories(root_ / "source" / "dir.bin");  // a directory is not a data file
  EXPECT_EQ(FindDataFile(dirs, "dir.bin"), std::nullopt);
  EXPECT_EQ(CandidateList(dirs, "a.bin"), (root_ / "env" / "a.bin").string() + ", " +
                                              (root_ / "source" / "a.bin").string() + ", " +
                                              (root_ / "missing" / "a.bin").string());
}

}  // namespace
}  // namespace mpdm
