#pragma once
// The wavelet map: a sparse 2D non-standard Haar wavelet quadtree of log-odds
// (docs/models.md §4, paper 001) over the world-aligned cells of core/WorldGrid.h (cell
// (ix, iy) covers [ix, ix+1) x [iy, iy+1) times cell_m).
//
// Transform (unnormalised, as in docs/models.md): a node of level l >= 1 covers a
// 2^l x 2^l block; with its children's scaling coefficients a = (lower x, lower y),
// b = (upper x, lower y), c = (lower x, upper y), d = (upper x, upper y) it stores three
// details
//     dx = (a - b + c - d)/4   dy = (a + b - c - d)/4   dxy = (a - b - c + d)/4
// and its own scaling s = (a + b + c + d)/4 (the block mean) is implied by its parent.
// Only the root's scaling is stored. Level-0 "children" are the cells themselves.
//
// Layout and growth. The root of level L covers [-2^(L-1), 2^(L-1))^2, so every block
// of level l < L is aligned to multiples of 2^l in world cells (the coarse views are
// world-aligned, which the tile pyramid needs) while the map can grow in every
// direction: when a write falls outside, the root doubles around the origin and each of
// its four children is re-parented under a new node of level L that holds it in the
// corner towards the origin (exact: the new coefficients are the old ones divided by 4).
//
// Unknown versus 0 (decision). Log-odds 0 means both "never observed" and "observed,
// even". A parallel "observed" channel lives in the same tree: every cell has an
// observed bit (set the first time it receives a non-zero update), a pruned block is
// either wholly observed or wholly unobserved, and inner nodes keep the count of
// observed cells below them. Why: the bits cost 2 bytes per inner node and nothing per
// finest node, a separate bit tree would duplicate the structure (and its pointers),
// and the counts make a coarse view's "fraction observed" as cheap as its mean, which
// is what a tile renderer needs (mean over observed cells = mean * 4^l / count).
//
// Lossless pruning is kept after every update: a child that is a leaf with zero details
// and a uniform observed state is removed (its block is then uniform, value given by
// the parent). compress() additionally drops small details (lossy, bounded).
//
// Arithmetic. Coefficients are stored as float; every update reconstructs the touched
// children's values in double, applies the update at the finest level that is needed,
// and transforms back (the transform is linear, so this equals adding the update's
// coefficients, but a block whose new values are equal gets details that are exactly
// 0 and is pruned; adding transformed deltas would leave rounding residue ~1e-7 in
// every detail and nothing would ever be pruned). The only error is the rounding of
// stored coefficients: a few float ulps per update along a cell's path.
//
// Clamping. Log-odds maps are clamped (+-7 in fusion); the clamp is not linear. addDelta
// and addPatch store exactly what they are given, so a caller that keeps a clamped map
// adds (clamped_new - old) per cell. fusePatch and rasterize(kLazy) clamp each cell
// inside the tree (new = clamp(old + update) where update != 0, as WorldGrid::add), and
// snap values within 2e-6 * clamp of a bound onto it wherever they pass (rounding
// noise would otherwise keep saturated neighbours from being pruned): their result
// equals the dense clamped map within that plus float rounding.
//
// Hierarchical rasterization (paper 001, Algorithms 1 and 2) of a polar model straight
// into the tree: see rasterize(), wavelet/WaveletRasterizer.h and
// wavelet/PolarFootprint.h. The Haar step is wavelet/HaarStep.h, the update recursion
// wavelet/WaveletUpdater.h, the file format wavelet/WaveletMapCodec.h.
//
// Not thread-safe: one writer, or readers under the owner's lock.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "core/Expected.h"
#include "core/PolarModel.h"
#include "core/Pose2.h"
#include "core/WorldGrid.h"
#include "wavelet/PolarFootprint.h"
#include "wavelet/WaveletRasterizer.h"

namespace tessera {

struct WaveletMapOptions {
  double cell_m = 0.05;  // world cell size (m); used by rasterize() only
  Status validate() const;
};

struct CompressStats {
  int64_t details_dropped = 0;
  int64_t nodes_removed = 0;
  // Max over cells of the sum of |dropped detail| over the nodes on the cell's path:
  // no cell moved by more than this (plus float rounding); <= 3 * threshold * depth.
  double max_error_bound = 0.0;
};

class WaveletMap {
 public:
  static constexpr int kMinRootLevel = 2;
  // The root covers at most [-2^30, 2^30)^2 cells (+-53,000 km at 5 cm), so that an
  // observed count (<= 4^31) fits 64 bits.
  static constexpr int kMaxRootLevel = 31;
  // |coefficient| above this is refused on load (log-odds never get near it).
  static constexpr float kMaxAbsCoefficient = 1e9f;

  explicit WaveletMap(WaveletMapOptions options = {});  // TESSERA_CHECKs options.validate()

  double cellSize() const { return cell_m_; }
  int rootLevel() const { return root_level_; }
  // Cells covered by the root: [-2^(L-1), 2^(L-1))^2.
  CellBounds rootBounds() const;

  // --- Updates (linear: the map stores what it is given) --------------------------------
  // Errors: kOutOfRange when the cell lies beyond what kMaxRootLevel covers;
  // kInvalidArgument for a non-finite delta. A zero delta changes nothing.
  Status addDelta(int64_t ix, int64_t iy, float delta);
  // deltas: row-major over `bounds` (row = y), width * height values. Cells with a
  // non-zero delta become observed. The patch is applied bottom-up in one pass over the
  // touched nodes (blocks whose deltas are all 0 are skipped in O(1)).
  Status addPatch(const CellBounds& bounds, const float* row_major_deltas);
  // Clamped fusion of a dense update: new = clamp(old + u) for every cell with u != 0.
  Status fusePatch(const CellBounds& bounds, const float* row_major_updates, float clamp_log_odds);
  // Hierarchical rasterization of one polar model seen from T_world_sensor.
  Status rasterize(const PolarModel& model, const Pose2& T_world_sensor, const RasterOptions& options,
                   RasterStats* stats = nullptr);

  // --- Reads -----------------------------------------------------------------------------
  // Root scaling plus the details along the path (log depth). 0 outside the root.
  float cell(int64_t ix, int64_t iy) const;
  bool observed(int64_t ix, int64_t iy) const;
  // Scaling coefficients of level `level`: block (jx, jy) of that level covers cells
  // [jx 2^l, (jx+1) 2^l) x [jy 2^l, (jy+1) 2^l), and its value is the block's mean
  // (unobserved cells count as 0). region is in those block indices; out (and
  // observed_fraction, when given) are row-major, region width * height. Errors:
  // kInvalidArgument for a level outside [0, 62] or an empty region.
  Status readLevel(int level, const CellBounds& region, float* out, float* observed_fraction = nullptr) const;
  // The three details of the node covering block (jx, jy) of `level` (1 <= level <
  // rootLevel()); zeros where that node was pruned or lies outside the root.
  std::array<float, 3> details(int level, int64_t jx, int64_t jy) const;
  float rootScaling() const { return root_scaling_; }
  std::array<float, 3> rootDetails() const { return {root_.d[0], root_.d[1], root_.d[2]}; }
  int64_t observedCount() const;

  // --- Maintenance -----------------------------------------------------------------------
  // Removes every child that is a leaf with zero details and a uniform observed state
  // (updates already do this where they touch, so this normally removes nothing).
  // Returns the number of nodes removed.
  int64_t prune();
  // Lossy: sets every detail with |d| < threshold to 0, then prunes. Errors:
  // kInvalidArgument for a negative or non-finite threshold.
  Expected<CompressStats> compress(float threshold);
  // Repacks the node pools in depth-first order with no slack (after many updates the
  // pools hold freed slots and growth reserve, at most a quarter of their nodes;
  // bytesUsed counts them).
  void compact();

  // --- Memory ----------------------------------------------------------------------------
  // Live nodes, root included.
  size_t nodeCount() const;
  // Live nodes per level (index = level, 1..rootLevel()).
  std::vector<size_t> nodeCountsByLevel() const;
  // Heap bytes held: the pools' capacity (nodes live in pools, 24 B per inner node and
  // 12 B per finest-level node, no per-node allocator header), their free lists and
  // this object.
  size_t bytesUsed() const;
  // What bytesUsed() would be after compact(): the live nodes and this object.
  size_t compactedBytes() const;

  // --- Persistence -----------------------------------------------------------------------
  // Little-endian: magic "TWVM", version, cell size, root level and scaling, node counts,
  // nodes in depth-first order, CRC-32 of everything before it (wavelet/WaveletMapCodec.h).
  std::vector<uint8_t> serialize() const;
  // Validates everything (magic, version, sizes, finite and bounded values, tree
  // structure, canonical pruned form, checksum); kParse / kInconsistent / kOutOfRange on
  // malformed bytes, never a crash.
  static Expected<WaveletMap> Deserialize(std::span<const uint8_t> bytes);

  // Internal node types (public so the library's internal helpers can name them;
  // wavelet/WaveletNodes.h).
  struct FineNode {  // level 1: its children are cells
    float d[3] = {0.0f, 0.0f, 0.0f};
  };
  struct InnerNode {  // level >= 2
    float d[3] = {0.0f, 0.0f, 0.0f};
    uint32_t children = 0;        // first node of its child group in the pool of level - 1
    uint32_t observed_count = 0;  // observed cells below; kept for level <= 15 only
    // Level 2: one bit per cell of the 4x4 block (bit 4 * child + cell). Level >= 3: bit i
    // set when child i is absent and wholly observed.
    uint16_t observed = 0;
    uint8_t child_mask = 0;  // bit i: child i is a node (else its block is uniform)
    uint8_t unused = 0;
  };

 private:
  // Node storage; its members are defined in wavelet/WaveletNodes.h.
  template <class Node>
  struct Pool {
    std::vector<Node> slots;
    std::array<std::vector<uint32_t>, 5> free;  // free groups by size 1..4
    size_t live = 0;
    uint32_t allocate(int size);
    void release(uint32_t first, int size);
    size_t bytes() const;
  };
  template <class P>
  friend struct WaveletUpdater;   // wavelet/WaveletUpdater.h
  friend struct WaveletMapCodec;  // wavelet/WaveletMapCodec.h
  friend struct LevelReader;      // wavelet/LevelReader.cc
  friend struct MapMaintenance;   // wavelet/WaveletMap.cc

  Status ensureCovers(const CellBounds& bounds);
  void grow();

  double cell_m_;
  int root_level_ = kMinRootLevel;
  float root_scaling_ = 0.0f;
  InnerNode root_;
  Pool<InnerNode> inner_;
  Pool<FineNode> fine_;
};

}  // namespace tessera
