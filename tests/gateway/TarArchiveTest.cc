// The ustar writer of /map.tar (gateway/TarArchive.h): its header by hand, and the
// system's tar reading it back.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "gateway/TarArchive.h"

namespace tessera {
namespace {

TEST(TarArchive, HeaderFieldsAndPaddingAreUstars) {
  TarArchive t;
  ASSERT_TRUE(t.add("map.yaml", "image: map.pgm\n", 1798000000).ok());
  const std::string a = t.finish();
  ASSERT_EQ(a.size(), 512u + 512u + 1024u);  // header, one padded block, end blocks
  EXPECT_EQ(a.substr(0, 9), std::string("map.yaml\0", 9));
  EXPECT_EQ(a.substr(124, 12), std::string("00000000017\0", 12));  // 15 bytes, octal
  EXPECT_EQ(a.substr(136, 12), std::string("15312646600\0", 12));  // 1798000000 octal
  EXPECT_EQ(a[156], '0');
  EXPECT_EQ(a.substr(257, 8), std::string("ustar\0" "00", 8));
  // The checksum: the header's bytes summed with the checksum field as spaces.
  std::string h = a.substr(0, 512);
  const unsigned stored = static_cast<unsigned>(std::strtoul(h.substr(148, 7).c_str(), nullptr, 8));
  h.replace(148, 8, 8, ' ');
  unsigned sum = 0;
  for (unsigned char c : h) sum += c;
  EXPECT_EQ(stored, sum);
  EXPECT_EQ(a.substr(512, 15), "image: map.pgm\n");
  EXPECT_EQ(a.find_first_not_of('\0', 512 + 15), std::string::npos);  // padding and end: zeros
}

TEST(TarArchive, RefusesNamesTarCannotHoldAsOneMember) {
  TarArchive t;
  EXPECT_FALSE(t.add("", "x", 0).ok());
  EXPECT_FALSE(t.add("dir/map.pgm", "x", 0).ok());
  EXPECT_FALSE(t.add(std::string(100, 'a'), "x", 0).ok());
  EXPECT_FALSE(t.add(std::string("a\0b", 3), "x", 0).ok());
  EXPECT_TRUE(t.add(std::string(99, 'a'), "", 0).ok());
}

TEST(TarArchive, TheSystemsTarExtractsTheSameBytes) {
  if (std::system("command -v tar > /dev/null 2>&1") != 0) GTEST_SKIP() << "needs tar";
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("tessera-tar-test-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                                     "-" + std::to_string(std::rand()));
  std::filesystem::create_directories(dir);
  std::string pgm = "P5\n3 2\n255\n";
  for (int i = 0; i < 600; ++i) pgm.push_back(static_cast<char>(i % 256));  // binary, across a block boundary
  TarArchive t;
  ASSERT_TRUE(t.add("map.yaml", "image: map.pgm\nresolution: 0.05\n", 1798000000).ok());
  ASSERT_TRUE(t.add("map.pgm", pgm, 1798000000).ok());
  {
    std::ofstream f(dir / "map.tar", std::ios::binary);
    f << t.finish();
  }
  const std::string cmd = "cd '" + dir.string() + "' && tar -xf map.tar";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  auto read = [&](const char* name) {
    std::ifstream f(dir / name, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  };
  EXPECT_EQ(read("map.yaml"), "image: map.pgm\nresolution: 0.05\n");
  EXPECT_EQ(read("map.pgm"), pgm);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace tessera
