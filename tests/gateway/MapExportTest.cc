#include "gateway/MapExport.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <sstream>
#include <string>

#include "core/LogOdds.h"
#include "gateway/WorldGridMapSource.h"

namespace tessera {
namespace {

// map_server's reading of a trinary map (negate 0): what a cell becomes.
enum class Occ { kFree, kOccupied, kUnknown };
Occ MapServerReads(uint8_t pixel, double occupied_thresh, double free_thresh) {
  const double occ = (255.0 - pixel) / 255.0;
  if (occ > occupied_thresh) return Occ::kOccupied;
  if (occ < free_thresh) return Occ::kFree;
  return Occ::kUnknown;
}
Occ Expected(float l) {
  if (std::isnan(l)) return Occ::kUnknown;
  const double p = ProbabilityFromLogOdds(l);
  return p > 0.65 ? Occ::kOccupied : p < 0.196 ? Occ::kFree : Occ::kUnknown;
}

std::map<std::string, std::string> ParseYaml(const std::string& text) {
  std::map<std::string, std::string> kv;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const size_t c = line.find(": ");
    if (c != std::string::npos) kv[line.substr(0, c)] = line.substr(c + 2);
  }
  return kv;
}

struct Pgm {
  int width = 0, height = 0, maxval = 0;
  std::string pixels;
};
// P5 with comments, as netpbm defines it.
Pgm ParsePgm(const std::string& data) {
  Pgm p;
  size_t i = 0;
  const auto token = [&]() {
    while (i < data.size()) {
      if (data[i] == '#') {
        while (i < data.size() && data[i] != '\n') ++i;
      } else if (std::isspace(static_cast<unsigned char>(data[i]))) {
        ++i;
      } else {
        break;
      }
    }
    const size_t s = i;
    while (i < data.size() && !std::isspace(static_cast<unsigned char>(data[i]))) ++i;
    return data.substr(s, i - s);
  };
  EXPECT_EQ(token(), "P5");
  p.width = std::stoi(token());
  p.height = std::stoi(token());
  p.maxval = std::stoi(token());
  ++i;  // the one whitespace byte before the raster
  p.pixels = data.substr(i);
  return p;
}

constexpr float kExportClamp = 50.0f;

void SetCell(WorldGridMapSource& s, int64_t x, int64_t y, float l) {
  s.apply({x, y, x + 1, y + 1}, [&](WorldGrid& g) {
    g.add(x, y, 1.0f, kExportClamp);  // observe, then set the exact value
    g.add(x, y, l - g.get(x, y), kExportClamp);
  });
}

TEST(MapExport, YamlAndPgmRoundTripThroughMapServerRules) {
  WorldGridMapSource s(0.05);
  // Values at and around the thresholds (as log-odds of p), plus clear ones.
  const float l065 = static_cast<float>(LogOddsFromProbability(0.65));
  const float l0196 = static_cast<float>(LogOddsFromProbability(0.196));
  const std::vector<float> vals = {-20.0f, 20.0f, 0.0f, l065 + 1e-3f, l065 - 1e-3f, l0196 + 1e-3f, l0196 - 1e-3f};
  int64_t x = -7;
  for (float v : vals) SetCell(s, x++, 3, v);
  SetCell(s, 10, -4, 2.0f);  // bounds [-7, 11) x [-4, 4)
  auto plan = PlanMapExport(s, {});
  ASSERT_TRUE(plan.ok()) << plan.error().ToString();
  EXPECT_EQ(plan->width, 18);
  EXPECT_EQ(plan->height, 8);
  const auto yaml = ParseYaml(MapYaml(*plan, "map.pgm"));
  EXPECT_EQ(yaml.at("image"), "map.pgm");
  EXPECT_EQ(yaml.at("negate"), "0");
  EXPECT_EQ(yaml.at("mode"), "trinary");
  const double occ_t = std::stod(yaml.at("occupied_thresh")), free_t = std::stod(yaml.at("free_thresh"));
  EXPECT_DOUBLE_EQ(occ_t, 0.65);
  EXPECT_DOUBLE_EQ(free_t, 0.196);
  const double res = std::stod(yaml.at("resolution"));
  EXPECT_DOUBLE_EQ(res, 0.05);
  // origin: [x, y, yaw] of the lower-left pixel's corner.
  double ox = 0, oy = 0, yaw = 1;
  ASSERT_EQ(std::sscanf(yaml.at("origin").c_str(), "[%lf, %lf, %lf]", &ox, &oy, &yaw), 3);
  EXPECT_NEAR(ox, -7 * 0.05, 1e-9);
  EXPECT_NEAR(oy, -4 * 0.05, 1e-9);
  EXPECT_EQ(yaw, 0.0);

  auto pgm_text = MapPgm(s, *plan);
  ASSERT_TRUE(pgm_text.ok());
  const Pgm pgm = ParsePgm(*pgm_text);
  ASSERT_EQ(pgm.width, 18);
  ASSERT_EQ(pgm.height, 8);
  EXPECT_EQ(pgm.maxval, 255);
  ASSERT_EQ(pgm.pixels.size(), 18u * 8u);
  // Every pixel, read as map_server would, against the source: image row r is
  // world row max_y - 1 - r (north first), column c world column min_x + c.
  s.read([&](const WorldGrid& g) {
    for (int r = 0; r < pgm.height; ++r)
      for (int c = 0; c < pgm.width; ++c) {
        const uint8_t px = static_cast<uint8_t>(pgm.pixels[static_cast<size_t>(r * pgm.width + c)]);
        EXPECT_TRUE(px == 0 || px == 254 || px == 205) << int(px);
        const int64_t cx = static_cast<int64_t>(std::floor(ox / res + 0.5)) + c;
        const int64_t cy = static_cast<int64_t>(std::floor(oy / res + 0.5)) + (pgm.height - 1 - r);
        EXPECT_EQ(MapServerReads(px, occ_t, free_t), Expected(g.get(cx, cy))) << cx << "," << cy;
      }
  });
  // The threshold cells specifically (row 3 is image row 0).
  const auto at = [&](int64_t wx) { return static_cast<uint8_t>(pgm.pixels[static_cast<size_t>(wx + 7)]); };
  EXPECT_EQ(at(-7), kPgmFree);
  EXPECT_EQ(at(-6), kPgmOccupied);
  EXPECT_EQ(at(-5), kPgmUnknown);   // p = 0.5
  EXPECT_EQ(at(-4), kPgmOccupied);  // just above 0.65
  EXPECT_EQ(at(-3), kPgmUnknown);   // just below 0.65
  EXPECT_EQ(at(-2), kPgmUnknown);   // just above 0.196
  EXPECT_EQ(at(-1), kPgmFree);      // just below 0.196
  EXPECT_EQ(at(0), kPgmUnknown);    // never observed
}

TEST(MapExport, CoarserLevelAndLimit) {
  WorldGridMapSource s(0.1);
  for (int64_t x = 0; x < 100; ++x) SetCell(s, x, x / 2, x < 50 ? -5.0f : 5.0f);
  MapExportOptions o;
  o.level = 2;
  auto plan = PlanMapExport(s, o);
  ASSERT_TRUE(plan.ok());
  EXPECT_EQ(plan->width, 25);   // [0, 100) / 4
  EXPECT_EQ(plan->height, 13);  // [0, 50) / 4 -> blocks 0..12
  EXPECT_DOUBLE_EQ(plan->resolution_m, 0.4);
  auto pgm = MapPgm(s, *plan);
  ASSERT_TRUE(pgm.ok());
  const Pgm p = ParsePgm(*pgm);
  EXPECT_EQ(p.width, 25);
  EXPECT_EQ(p.height, 13);
  // Block (0, 0) = cells x 0..3, y 0..3: cells (0,0),(1,0),(2,1),(3,1) all free; it
  // is the bottom-left pixel.
  EXPECT_EQ(static_cast<uint8_t>(p.pixels[static_cast<size_t>(12 * 25 + 0)]), kPgmFree);
  EXPECT_EQ(static_cast<uint8_t>(p.pixels[static_cast<size_t>(0 * 25 + 24)]), kPgmOccupied);  // block (24, 12)
  auto png = MapPng(s, *plan);
  ASSERT_TRUE(png.ok());
  EXPECT_EQ(png->at(1), 'P');

  o.level = 0;
  o.max_cells = 100 * 50 - 1;
  auto big = PlanMapExport(s, o);
  ASSERT_FALSE(big.ok());
  EXPECT_EQ(big.error().kind, ErrorKind::kOutOfRange);
  EXPECT_NE(big.error().message.find("level"), std::string::npos);
  o.level = 41;
  EXPECT_EQ(PlanMapExport(s, o).error().kind, ErrorKind::kInvalidArgument);
}

TEST(MapExport, EmptyMapIsOneUnknownPixel) {
  WorldGridMapSource s(0.1);
  auto plan = PlanMapExport(s, {});
  ASSERT_TRUE(plan.ok());
  auto pgm = MapPgm(s, *plan);
  ASSERT_TRUE(pgm.ok());
  const Pgm p = ParsePgm(*pgm);
  EXPECT_EQ(p.width, 1);
  EXPECT_EQ(p.height, 1);
  EXPECT_EQ(static_cast<uint8_t>(p.pixels.at(0)), kPgmUnknown);
}

}  // namespace
}  // namespace tessera
