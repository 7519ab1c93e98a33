// core/files.hpp: a file appears whole under its final name or not at all.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "talus/core/error.hpp"
#include "talus/core/files.hpp"

namespace fs = std::filesystem;
using namespace talus;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("talus_files_" + name);
  fs::remove_all(d);
  return d;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

TEST(Files, TextIsWrittenWholeIntoANewFolderAndReplacesTheOldFile) {
  const fs::path d = fresh_dir("text");
  const std::string path = (d / "sub" / "out.json").string();
  core::write_text_atomically(path, "{\"a\": 1}\n");
  EXPECT_EQ(read(path), "{\"a\": 1}\n");
  core::write_text_atomically(path, "{\"a\": 2}\n");
  EXPECT_EQ(read(path), "{\"a\": 2}\n");
  EXPECT_FALSE(fs::exists(core::temporary_path(path)));
  fs::remove_all(d);
}

TEST(Files, AFailedWriteLeavesNeitherTheFileNorItsTemporary) {
  const fs::path d = fresh_dir("fail");
  fs::create_directories(d);
  // The folder is a regular file: nothing can be written below it.
  std::ofstream(d / "blocker") << "x";
  const std::string path = (d / "blocker" / "out.csv").string();
  try {
    core::write_text_atomically(path, "a,b\n");
    ADD_FAILURE() << "no error";
  } catch (const RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("blocker"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(path));
  // A rename that cannot happen (onto an existing folder) keeps the old target, removes the
  // temporary and names both paths.
  fs::create_directories(d / "target");
  std::ofstream(d / "target" / "kept") << "old";
  const std::string tmp = (d / "file.tmp").string();
  std::ofstream(tmp) << "new";
  try {
    core::move_into_place(tmp, (d / "target").string());
    ADD_FAILURE() << "no error";
  } catch (const RuntimeError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("file.tmp"), std::string::npos) << m;
    EXPECT_NE(m.find("target"), std::string::npos) << m;
  }
  EXPECT_FALSE(fs::exists(tmp));
  EXPECT_EQ(read(d / "target" / "kept"), "old");
  fs::remove_all(d);
}
