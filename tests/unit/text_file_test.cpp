// Reading a whole text file safely (skid/text_file.hpp): the size limit is the one that keeps a
// wrong path (a log, an image) from exhausting memory at start-up. A file of exactly max_bytes is
// read; one byte more is refused before it is read, naming the path and the limit.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "skid/text_file.hpp"

namespace skid {
namespace {

std::string write_bytes(const std::string& name, std::size_t n) {
  const std::string path = ::testing::TempDir() + "skid_text_" + std::to_string(::getpid()) + name;
  std::ofstream(path) << std::string(n, 'x');
  return path;
}

TEST(TextFile, TheSizeLimitIsExactAndNamed) {
  const std::string at = write_bytes("at", 100), over = write_bytes("over", 101);
  std::string text, err;
  EXPECT_EQ(read_text_file(at, 100, &text, &err), TextFileError::kNone) << err;
  EXPECT_EQ(text.size(), 100u);
  text.clear();
  EXPECT_EQ(read_text_file(over, 100, &text, &err), TextFileError::kTooLarge);
  EXPECT_TRUE(text.empty()) << "refused before it is read";
  EXPECT_NE(err.find(over), std::string::npos) << err;
  EXPECT_NE(err.find("100"), std::string::npos) << err;
  std::remove(at.c_str());
  std::remove(over.c_str());
}

TEST(TextFile, ADirectoryIsNotARegularFile) {
  std::string text, err;
  EXPECT_EQ(read_text_file(::testing::TempDir(), 1000, &text, &err), TextFileError::kNotRegular);
  EXPECT_NE(err.find("not a regular file"), std::string::npos) << err;
}

}  // namespace
}  // namespace skid
