#include "wavelet/OctreePly.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <unordered_map>
#include <utility>
#include <vector>

namespace tessera {

namespace {

constexpr double kMaxAbsPlyBoundM = 1e6;
constexpr double kFaceToleranceBlocks = 1e-9;

// Block indices of any level lie in [-2^20, 2^20) (the largest root's voxels): offset by
// 2^20 they take 21 bits, three of them one key whose order is z, then y, then x.
constexpr int kKeyBits = 21;
constexpr int64_t kKeyOffset = int64_t{1} << (kKeyBits - 1);

uint64_t PackKey(int64_t x, int64_t y, int64_t z) {
  return (static_cast<uint64_t>(z + kKeyOffset) << (2 * kKeyBits)) |
         (static_cast<uint64_t>(y + kKeyOffset) << kKeyBits) | static_cast<uint64_t>(x + kKeyOffset);
}
int64_t UnpackAxis(uint64_t key, int axis) {
  return static_cast<int64_t>((key >> (axis * kKeyBits)) & ((uint64_t{1} << kKeyBits) - 1)) - kKeyOffset;
}

double Snap(double blocks) {
  const double r = std::round(blocks);
  return std::abs(blocks - r) <= kFaceToleranceBlocks * std::max(1.0, std::abs(r)) ? r : blocks;
}

// Blocks [first, last) of side side_m whose centre lies in [min_m, max_m), clipped to [lo, hi).
std::pair<int64_t, int64_t> CentreRange(double min_m, double max_m, double side_m, int64_t lo, int64_t hi) {
  const double a = std::ceil(Snap(min_m / side_m - 0.5)), b = std::ceil(Snap(max_m / side_m - 0.5));
  const auto first = static_cast<int64_t>(std::clamp(a, static_cast<double>(lo), static_cast<double>(hi)));
  const auto last = static_cast<int64_t>(std::clamp(b, static_cast<double>(lo), static_cast<double>(hi)));
  return {first, std::max(first, last)};
}

std::array<std::pair<double, double>, 3> Axes(const OctreeExportBox& b) {
  return {{{b.min_x_m, b.max_x_m}, {b.min_y_m, b.max_y_m}, {b.min_z_m, b.max_z_m}}};
}

void PutFloatLe(char* out, float v) {
  uint32_t u;
  std::memcpy(&u, &v, 4);
  if constexpr (std::endian::native == std::endian::big) u = __builtin_bswap32(u);
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((u >> (8 * i)) & 0xff);
}

}  // namespace

Status OctreePlyOptions::validate() const {
  if (!std::isfinite(occupied_threshold_log_odds))
    return MakeError(ErrorKind::kInvalidArgument, "occupied_threshold_log_odds must be finite");
  if (level < 0 || level > WaveletOctree::kMaxRootLevel)
    return MakeError(ErrorKind::kInvalidArgument, "level must be in [0, " +
                                                      std::to_string(WaveletOctree::kMaxRootLevel) + "], not " +
                                                      std::to_string(level));
  if (max_vertices < 0) return MakeError(ErrorKind::kInvalidArgument, "max_vertices must be >= 0");
  if (box_m) {
    const auto axes = Axes(*box_m);
    const char* names = "xyz";
    for (int a = 0; a < 3; ++a) {
      const auto [lo, hi] = axes[static_cast<size_t>(a)];
      if (!std::isfinite(lo) || !std::isfinite(hi) || std::abs(lo) > kMaxAbsPlyBoundM || std::abs(hi) > kMaxAbsPlyBoundM)
        return MakeError(ErrorKind::kInvalidArgument,
                         std::string("box_m ") + names[a] + " bounds must be finite and within +-1e6 m");
      if (!(lo < hi))
        return MakeError(ErrorKind::kInvalidArgument,
                         std::string("box_m min_") + names[a] + "_m must be below max_" + names[a] + "_m");
    }
  }
  return OkStatus();
}

Expected<OctreePlyStats> WriteOctreePly(const WaveletOctree& octree, const OctreePlyOptions& options,
                                        std::ostream& out) {
  if (Status s = options.validate(); !s.ok()) return s.error();
  const int L = options.level;
  const int64_t side = int64_t{1} << L;
  const double side_m = octree.options().voxel_m * static_cast<double>(side);
  // The root's blocks of level L (floor division: a level above the root's still has two a side).
  const VoxelBox root = octree.rootBox();
  std::array<int64_t, 3> first{root.min_x >> L, root.min_y >> L, root.min_z >> L};
  std::array<int64_t, 3> last{((root.max_x - 1) >> L) + 1, ((root.max_y - 1) >> L) + 1, ((root.max_z - 1) >> L) + 1};
  if (options.box_m) {
    const auto axes = Axes(*options.box_m);
    for (size_t a = 0; a < 3; ++a)
      std::tie(first[a], last[a]) = CentreRange(axes[a].first, axes[a].second, side_m, first[a], last[a]);
  }

  OctreePlyStats stats;
  std::unordered_map<uint64_t, float> blocks;  // exported block -> its largest value
  bool too_many = false;
  const VoxelBox region{first[0] * side, first[1] * side, first[2] * side,
                        last[0] * side,  last[1] * side,  last[2] * side};
  octree.forEachObserved(region, [&](const ObservedBlock& ob) {
    ++stats.blocks_visited;
    if (too_many || !(ob.log_odds > options.occupied_threshold_log_odds)) return;
    const BlockKey& k = ob.key;
    // The level-L blocks it lies in (one) or covers (2^(k.level - L) a side), clipped.
    std::array<int64_t, 3> lo{}, hi{};
    const std::array<int64_t, 3> kk{k.x, k.y, k.z};
    for (size_t a = 0; a < 3; ++a) {
      if (k.level >= L) {
        lo[a] = kk[a] << (k.level - L);
        hi[a] = (kk[a] + 1) << (k.level - L);
      } else {
        lo[a] = kk[a] >> (L - k.level);
        hi[a] = lo[a] + 1;
      }
      lo[a] = std::max(lo[a], first[a]);
      hi[a] = std::min(hi[a], last[a]);
      if (lo[a] >= hi[a]) return;
    }
    // A block of level >= L is disjoint from every other observed block: all new entries.
    const double count = static_cast<double>(hi[0] - lo[0]) * static_cast<double>(hi[1] - lo[1]) *
                         static_cast<double>(hi[2] - lo[2]);
    if (static_cast<double>(blocks.size()) + (k.level >= L ? count : 0.0) > static_cast<double>(options.max_vertices)) {
      too_many = true;
      return;
    }
    for (int64_t z = lo[2]; z < hi[2]; ++z)
      for (int64_t y = lo[1]; y < hi[1]; ++y)
        for (int64_t x = lo[0]; x < hi[0]; ++x) {
          auto [it, inserted] = blocks.try_emplace(PackKey(x, y, z), ob.log_odds);
          if (!inserted) it->second = std::max(it->second, ob.log_odds);
        }
    if (static_cast<int64_t>(blocks.size()) > options.max_vertices) too_many = true;
  });
  if (too_many)
    return MakeError(ErrorKind::kOutOfRange, "the export holds more than max_vertices (" +
                                                 std::to_string(options.max_vertices) +
                                                 ") vertices: a coarser level or a box makes it smaller");

  std::vector<std::pair<uint64_t, float>> sorted(blocks.begin(), blocks.end());
  std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  stats.vertices = static_cast<int64_t>(sorted.size());

  const bool ascii = options.format == PlyFormat::kAscii;
  char comment[160];
  std::snprintf(comment, sizeof comment,
                "comment tessera wavelet octree: voxel_m %.9g, level %d, threshold_log_odds %.9g\n",
                octree.options().voxel_m, L, static_cast<double>(options.occupied_threshold_log_odds));
  out << "ply\n"
      << (ascii ? "format ascii 1.0\n" : "format binary_little_endian 1.0\n") << comment << "element vertex "
      << stats.vertices << "\n"
      << "property float x\nproperty float y\nproperty float z\nproperty float log_odds\nend_header\n";
  std::string body;
  body.reserve(static_cast<size_t>(std::min<int64_t>(stats.vertices, int64_t{1} << 16)) * (ascii ? 48 : 16));
  auto centre = [&](uint64_t key, int axis) {
    return static_cast<float>((static_cast<double>(UnpackAxis(key, axis)) + 0.5) * side_m);
  };
  for (const auto& [key, value] : sorted) {
    if (ascii) {
      char line[96];
      const int len = std::snprintf(line, sizeof line, "%.9g %.9g %.9g %.9g\n", static_cast<double>(centre(key, 0)),
                                    static_cast<double>(centre(key, 1)), static_cast<double>(centre(key, 2)),
                                    static_cast<double>(value));
      body.append(line, static_cast<size_t>(len));
    } else {
      char v[16];
      PutFloatLe(v, centre(key, 0));
      PutFloatLe(v + 4, centre(key, 1));
      PutFloatLe(v + 8, centre(key, 2));
      PutFloatLe(v + 12, value);
      body.append(v, 16);
    }
    if (body.size() >= (size_t{1} << 20)) {
      out.write(body.data(), static_cast<std::streamsize>(body.size()));
      body.clear();
    }
  }
  out.write(body.data(), static_cast<std::streamsize>(body.size()));
  out.flush();
  if (!out) return MakeError(ErrorKind::kIo, "writing the PLY failed");
  return stats;
}

Expected<std::string> OctreePlyString(const WaveletOctree& octree, const OctreePlyOptions& options,
                                      OctreePlyStats* stats) {
  std::ostringstream out;
  auto written = WriteOctreePly(octree, options, out);
  if (!written.ok()) return written.error();
  if (stats != nullptr) *stats = *written;
  return std::move(out).str();
}

}  // namespace tessera
