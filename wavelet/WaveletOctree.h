#pragma once
// The wavelet octree: a sparse 3D non-standard Haar wavelet tree of log-odds (docs/models.md
// §4, paper 001), the 3D sibling of the quadtree in wavelet/WaveletMap.h and built by
// the same rules. Voxel (x, y, z) covers [x, x+1) x [y, y+1) x [z, z+1) times voxel_m.
//
// Transform (unnormalised, wavelet/OctreeHaarStep.h). A node of level l >= 1 covers a
// block of 2^l voxels a side; with its eight children's scaling coefficients c_q
// (q = qx + 2 qy + 4 qz) it stores seven details
//     d_m = (1/8) sum over q of (-1)^popcount(m & q) c_q,   m = 1..7,
// (d_1 along x, d_2 y, d_3 xy, d_4 z, d_5 xz, d_6 yz, d_7 xyz) and its own scaling (the
// block mean) is implied by its parent; c_q = s + sum over m of (-1)^popcount(m & q) d_m.
// Only the root's scaling is stored. Level-0 "children" are the voxels themselves.
//
// Layout and growth, as the quadtree's: the root of level L covers [-2^(L-1), 2^(L-1))^3,
// so every block of level l < L is aligned to multiples of 2^l (BlockKey) while the tree
// grows in every direction. A write outside makes the root double around the origin:
// each old child q moves under a new node of level L that holds it in the corner
// towards the origin (child 7 - q; exact, the new details are the old values / 8). The
// extent is bounded by options.max_root_level; a write beyond it is refused (kOutOfRange).
//
// Unknown versus 0. Every voxel has an observed state, set the first time it receives
// a non-zero update; "never observed" reads VoxelState::kUnknown, which observed
// log-odds 0 is not. A node of level 1 holds one observed bit per voxel; a node of
// level >= 2 one bit per child that is pruned and wholly observed; a pruned block is
// wholly observed or wholly unknown. Nodes of level <= 10 keep the count of observed
// voxels below them (8^10 fits 32 bits), so a block's observed mean costs its path, not
// its subtree. Unknown voxels read 0 in the coefficients.
//
// Pruning is lossless and kept after every update: a child with zero details, no
// children and a uniform observed state is removed (its block is uniform, its value
// given by the parent).
//
// Block updates. An update is a walk from the root that, per child block, keeps it,
// recurses, or (a block wholly inside the update with one delta) adds the delta to that
// child's scaling coefficient alone: its details do not change, so a node-aligned block
// of 2^k voxels a side costs its path from the root, whatever 8^k is (addBlock; the
// hierarchical rasterizer's "wholly free" step). With UpdateRule::kAddClamped the clamp
// is not linear, so such a block costs O(1) where it is uniform (pruned) and otherwise
// its stored nodes, never its voxels.
//
// Arithmetic and the lossless bound. Coefficients are stored as float. Every update
// reconstructs the touched children's values in double from the stored floats, applies
// the update and transforms back, so a block whose new values are equal gets exactly
// zero details and is pruned (adding transformed deltas would leave rounding residue in
// every detail). Untouched coefficients keep their values; each rewritten one is rounded
// once (relative error <= 2^-24). A voxel's value is the root scaling plus seven
// details per level of its path, each at most V (the largest |value| in that node's
// block: a detail is a signed mean of child means), so one update moves any voxel by at
// most (1 + 7 L) 2^-24 V beyond its exact effect, and after U updates
//     |voxel() - exact| <= (U (1 + 7 L) + 1) 2^-24 V_max   (+ the clamp snap below),
// V_max the largest |value| the tree held, a growth step counting as an update (it
// rewrites the root) and the 1 for the read's own rounding to float. A block mean has
// the same bound; its observed mean (mean * voxels / observed) that times voxels /
// observed. That is the worst case (every rounding one way, every detail at V); in
// practice errors stay within a few ulps (tests/wavelet/WaveletOctreeTest.cc prints them).
//
// Clamping, as the quadtree's fusePatch: UpdateRule::kAdd stores exactly what it is given;
// kAddClamped gives new = clamp(old + delta) on every voxel with delta != 0,
// clamp = options.clamp_log_odds, and snaps values within 2e-6 * clamp of a bound onto
// it wherever the walk passes (rounding noise would otherwise keep saturated
// neighbours from being pruned): it equals the dense clamped map within that plus the
// bound above.
//
// The Haar step is wavelet/OctreeHaarStep.h, the update walk wavelet/WaveletOctreeUpdater.h,
// the node pools wavelet/WaveletOctreeNodes.h, the file format wavelet/WaveletOctreeCodec.h.
// Pure: the standard library and core/ only (the codec adds zlib's CRC). Not thread-safe: one writer, or readers
// under the owner's lock.
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "core/Expected.h"

namespace tessera {

struct WaveletOctreeOptions {
  double voxel_m = 0.05;         // voxel edge (m): kept with the tree and in its file
  int max_root_level = 21;       // the root covers at most [-2^(L-1), 2^(L-1))^3 voxels
  float clamp_log_odds = 7.0f;   // bound of UpdateRule::kAddClamped, |log-odds| <= this
  Status validate() const;
};

// One voxel, in voxel indices.
struct VoxelKey {
  int64_t x = 0, y = 0, z = 0;
};

// A box of voxels, half-open on every axis.
struct VoxelBox {
  int64_t min_x = 0, min_y = 0, min_z = 0, max_x = 0, max_y = 0, max_z = 0;
  bool empty() const { return max_x <= min_x || max_y <= min_y || max_z <= min_z; }
  bool contains(const VoxelKey& v) const {
    return v.x >= min_x && v.x < max_x && v.y >= min_y && v.y < max_y && v.z >= min_z && v.z < max_z;
  }
};

// The node-aligned block of 2^level voxels a side whose first voxel is (x, y, z) 2^level.
struct BlockKey {
  int level = 0;
  int64_t x = 0, y = 0, z = 0;
  static BlockKey Containing(const VoxelKey& v, int level) { return {level, v.x >> level, v.y >> level, v.z >> level}; }
  VoxelBox box() const {
    const int64_t n = int64_t{1} << level;
    return {x * n, y * n, z * n, (x + 1) * n, (y + 1) * n, (z + 1) * n};
  }
};

// One voxel's delta, for batched updates.
struct VoxelDelta {
  VoxelKey voxel;
  float delta = 0.0f;
};

// kAdd: new = old + delta (linear; what the coefficients can add to a whole block at
// once). kAddClamped: new = clamp(old + delta) per voxel, as WorldGrid::add.
enum class UpdateRule { kAdd, kAddClamped };

enum class VoxelState : uint8_t { kUnknown, kObserved };

struct VoxelRead {
  float log_odds = 0.0f;  // 0 when unknown
  VoxelState state = VoxelState::kUnknown;
};

struct BlockRead {
  float mean_log_odds = 0.0f;           // over every voxel, unknown ones as 0 (the scaling coefficient)
  float observed_mean_log_odds = 0.0f;  // over the observed voxels only; 0 when none is
  uint64_t observed_voxels = 0;
  uint64_t voxels = 0;  // 8^level
};

// A maximal uniform observed block (level >= 1, a pruned child) or one observed voxel
// (level 0) of the tree, and its value.
struct ObservedBlock {
  BlockKey key;
  float log_odds = 0.0f;
};

class WaveletOctree {
 public:
  static constexpr int kMinRootLevel = 2;
  // The root covers at most [-2^20, 2^20)^3 voxels (+-52 km at 5 cm), so that an
  // observed count (<= 8^21 = 2^63) fits 64 bits.
  static constexpr int kMaxRootLevel = 21;
  // |coefficient| above this is refused on load (log-odds never get near it).
  static constexpr float kMaxAbsCoefficient = 1e9f;
  // The largest addPatch, in voxels (256^3: its skip table costs 4 bytes a voxel).
  static constexpr int64_t kMaxPatchVoxels = int64_t{1} << 24;
  // The largest addDeltas batch (its sort costs 16 bytes a delta).
  static constexpr size_t kMaxBatchDeltas = size_t{1} << 26;

  explicit WaveletOctree(WaveletOctreeOptions options = {});  // TESSERA_CHECKs options.validate()

  const WaveletOctreeOptions& options() const { return options_; }
  int rootLevel() const { return root_level_; }
  // Voxels covered by the root: [-2^(L-1), 2^(L-1))^3.
  VoxelBox rootBox() const;

  // --- Updates ---------------------------------------------------------------------------
  // Errors: kInvalidArgument for a non-finite delta, an empty box or a patch of the wrong
  // size; kOutOfRange beyond what options.max_root_level covers (nothing is changed). A
  // zero delta changes nothing and observes nothing.
  Status addDelta(const VoxelKey& voxel, float delta, UpdateRule rule = UpdateRule::kAdd);
  // The same delta on every voxel of a node-aligned block (level 0..max_root_level - 1):
  // cost independent of the block's voxel count (see "Block updates" above).
  Status addBlock(const BlockKey& block, float delta, UpdateRule rule = UpdateRule::kAdd);
  // The same delta on every voxel of any box: the walk adds it whole to every
  // node-aligned block inside the box and recurses only along its faces.
  Status addBox(const VoxelBox& box, float delta, UpdateRule rule = UpdateRule::kAdd);
  // Many voxels in one walk from the root (sorted along the Morton curve first): each
  // touched node is visited once, however many of the deltas lie below it, rather than
  // once per delta. Deltas for the same voxel apply in their given order (that matters
  // for kAddClamped). At most kMaxBatchDeltas.
  Status addDeltas(std::span<const VoxelDelta> deltas, UpdateRule rule = UpdateRule::kAdd);
  // One delta per voxel of `box`, x fastest, then y, then z (width * height * depth values,
  // at most kMaxPatchVoxels). Sub-blocks whose deltas are all 0 are skipped in O(1).
  Status addPatch(const VoxelBox& box, std::span<const float> deltas, UpdateRule rule = UpdateRule::kAdd);

  // --- Reads -----------------------------------------------------------------------------
  // The root scaling plus the details along the path (log depth); unknown outside the root.
  VoxelRead voxel(const VoxelKey& voxel) const;
  // A block's mean and observed count (level 0..kMaxRootLevel; the block may lie partly or
  // wholly outside the root, which holds unknown voxels). Cost: its path, plus for a
  // block above level 10 the nodes above level 10 below it. kInvalidArgument for a level
  // out of range.
  Expected<BlockRead> block(const BlockKey& block) const;
  // The seven details of the node of a block (1 <= level < rootLevel()); zeros where it
  // was pruned or lies outside the root.
  std::array<float, 7> details(const BlockKey& block) const;
  float rootScaling() const { return root_scaling_; }
  int64_t observedCount() const;
  // Calls visit for every maximal uniform observed block and every observed voxel that
  // meets `region` (a block may reach beyond it), in depth-first order.
  void forEachObserved(const VoxelBox& region, const std::function<void(const ObservedBlock&)>& visit) const;
  void forEachObserved(const std::function<void(const ObservedBlock&)>& visit) const;

  // --- Maintenance and memory ------------------------------------------------------------
  // Removes every prunable child (updates already do where they touch, so this normally
  // removes nothing). Returns the number of nodes removed.
  int64_t prune();
  // Repacks the node pools depth-first with no slack (freed slots and growth reserve).
  void compact();
  // Live nodes, root included.
  size_t nodeCount() const;
  // Live nodes per level (index = level, 1..rootLevel()).
  std::vector<size_t> nodeCountsByLevel() const;
  // Heap bytes held: the pools' capacity (40 B per node of level >= 2, 32 B per level-1
  // node, no per-node allocator header), their free lists and this object.
  size_t bytesUsed() const;
  // What bytesUsed() would be after compact().
  size_t compactedBytes() const;

  // --- Persistence (wavelet/WaveletOctreeCodec.h) ----------------------------------------
  std::vector<uint8_t> serialize() const;
  // Validates everything before trusting it; kParse / kInconsistent / kOutOfRange with a
  // message on malformed bytes, never a crash, memory bounded by the input's size.
  static Expected<WaveletOctree> Deserialize(std::span<const uint8_t> bytes);

  // Node types (public so the library's internal helpers can name them).
  struct FineNode {  // level 1: its children are voxels
    float d[7] = {0, 0, 0, 0, 0, 0, 0};
    uint8_t observed = 0;  // bit q: voxel q observed
  };
  struct InnerNode {  // level >= 2
    float d[7] = {0, 0, 0, 0, 0, 0, 0};
    uint32_t children = 0;        // first node of its child group in the pool of level - 1
    uint32_t observed_count = 0;  // observed voxels below; kept for level <= 10 only
    uint8_t child_mask = 0;       // bit q: child q is a node (else its block is uniform)
    uint8_t observed = 0;         // bit q: child q is absent and wholly observed
  };

 private:
  // Node storage in groups of 1..8 siblings, freed groups reused by size; members in
  // wavelet/WaveletOctreeNodes.h.
  template <class Node>
  struct Pool {
    std::vector<Node> slots;
    std::array<std::vector<uint32_t>, 9> free;
    size_t live = 0;
    uint32_t allocate(int size);
    void release(uint32_t first, int size);
    size_t bytes() const;
  };
  template <class P>
  friend struct WaveletOctreeUpdater;  // wavelet/WaveletOctreeUpdater.h
  friend struct WaveletOctreeCodec;    // wavelet/WaveletOctreeCodec.h
  friend struct OctreeWalks;           // wavelet/WaveletOctree.cc
  friend struct OctreeRewrites;        // wavelet/WaveletOctree.cc

  Status checkExtent(const VoxelBox& box) const;
  void ensureCovers(const VoxelBox& box);  // grows the root; the box passed checkExtent
  void grow();
  template <class P>
  void apply(P& policy);

  WaveletOctreeOptions options_;
  int root_level_ = kMinRootLevel;
  float root_scaling_ = 0.0f;
  InnerNode root_;
  Pool<InnerNode> inner_;
  Pool<FineNode> fine_;
};

}  // namespace tessera
