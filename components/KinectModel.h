#pragma once
// The Kinect depth sensor models of paper 002 (docs/models.md §5): the measured depth
// noise σ(z) of Table 5.1, the three inverse sensor models of §4.2 (ideal,
// Gaussian around the hit, and the chosen one: Gaussian before the hit only) and
// the overlapping-cell rule of §4.4 (Algorithm 2).
//
// The models are inverse models p(m | z) with hand-set levels, written into the
// polar model in log-odds relative to the prior, as the thesis's log-odds filter
// adds them (eq. 4.17, Algorithm 1): l = log p/(1-p) − log p0/(1-p0). A cell the
// beam says nothing about gets p = p0, i.e. 0. They are not the Bayesian forward
// model of paper 000; that one (components/TelemetricModel.h) can be run with the
// Kinect's σ through KinectTelemetricModelOptions below, so both share Table 5.1.
//
// Gaussian shape. Table 5.1's σ (2 mm at 1 m) is far below a 5 cm radial cell, so
// evaluating a Gaussian at cell centres would lose the hit whenever it falls near
// a cell edge. Instead each cell takes w = exp(−d²/2σ²), d the distance from the
// hit to the nearest point of the cell (0 for the cell holding the hit): the hit
// cell is exactly p_occ, a cell the noise can reach rises toward it, and as σ → 0
// the Gaussian models become the ideal one. w is cut to 0 beyond d = 4σ
// (w < 3.4e-4: log-odds below 3e-4 with the default levels, far under the wire
// quantum of 0.005), so the model ends exactly and truncates on the wire.
//
// Overlapping cells (§4.4): within one scan, a Cartesian cell already marked
// occupied by one beam must not be cleared by a neighbouring beam's free space
// (corners, grazing walls). The rule is about world cells, which the polar model
// does not have; it is applied in two places:
//   - in the sensor process (BuildKinectModel with OverlapRule::kProtectHitCells):
//     free values of polar cells whose centre lies in a world cell (of the fusion
//     grid's size, world-aligned as core/WorldGrid.h) holding a hit of the same
//     scan are set to 0, so after any warp those cells receive occupied evidence
//     and no free evidence from this scan. The sensor knows T_world_sensor and the
//     fusion cell size (--grid-cell-m), so this needs nothing from fusion.
//   - on a Cartesian patch of one scan's updates (ApplyOverlappingCellRule), the
//     exact form of Algorithm 2, for a fusion step that has the scan's hit cells.
#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "components/DiracModel.h"
#include "components/LaserScan.h"
#include "components/TelemetricModel.h"
#include "core/Expected.h"
#include "core/PolarModel.h"
#include "core/WorldGrid.h"

namespace tessera {

// Table 5.1 of paper 002: σ of 500 depth readings at each true distance.
struct KinectSigmaRow {
  double depth_m;
  double sigma_m;
};
inline constexpr std::array<KinectSigmaRow, 5> kKinectSigmaTable{{
    {1.0, 0.0022}, {2.0, 0.0077}, {3.0, 0.0154}, {4.0, 0.0229}, {5.0, 0.0355}}};

// σ of a depth reading at depth z (m). Linear between the rows. Below 1 m: clamped
// to 0.0022 (the first segment extrapolated would reach 0 at 0.6 m, inside the
// Kinect's 0.5 m range; real noise keeps falling, so this overstates it slightly,
// the safe side). Above 5 m: the last segment extended (0.0126 m per m): Kinect
// noise grows roughly with z², and the extension gives 0.048 m at 6 m against 0.051
// for a z² fit through 5 m, where clamping would give 0.0355 (30% low).
// Precondition: z finite and >= 0 (checked).
double KinectDepthSigma(double depth_m);

// TelemetricModel options with the Kinect σ: a Gaussian elementary model, the
// Table 5.1 rows plus, when max_range_m > 5 m, a row at max_range_m from the
// extension above (TelemetricModel clamps at its table's ends, so the two σ agree
// on [0, max_range_m]), cells = ceil(max_range_m / cell_m). Other fields default.
TelemetricModelOptions KinectTelemetricModelOptions(double max_range_m, double cell_m);

enum class KinectModelKind {
  kIdeal,         // free before the hit cell, occupied at it, nothing behind (§4.2.2)
  kGaussian,      // a Gaussian bump around the hit: rises from free before, decays to the prior behind (§4.2.3)
  kHalfGaussian,  // the thesis's choice: the Gaussian before the hit only, nothing behind (Fig. 4.15)
};
const char* ToString(KinectModelKind kind);  // "ideal", "gaussian", "half-gaussian"
Expected<KinectModelKind> ParseKinectModelKind(std::string_view name);

enum class OverlapRule {
  kNone,
  kProtectHitCells,  // §4.4 in polar form: no free value lands in a world cell holding a hit of this scan
};
const char* ToString(OverlapRule rule);  // "none", "protect-hits"
Expected<OverlapRule> ParseOverlapRule(std::string_view name);

struct KinectModelOptions {
  KinectModelKind kind = KinectModelKind::kHalfGaussian;
  // p(m | z) levels. The thesis gives none (its ideal model is 0/1, infinite in log-odds);
  // these are OctoMap's widely used hit/miss defaults for depth cameras.
  double p_occ = 0.7;   // at the hit
  double p_free = 0.4;  // between the sensor and the hit
  double prior = 0.5;   // p(m): the thesis uses 0.2 to 0.5 (0.5 makes its log-odds 0); needs p_free < prior < p_occ
  double range_cell_m = 0.05;  // radial cell of the published model
  NoReturnPolicy no_return = NoReturnPolicy::kDiscard;  // kNoImpact: p_free along the whole beam
  OverlapRule overlap = OverlapRule::kProtectHitCells;
  double grid_cell_m = 0.05;  // the fusion grid's cell size (world-aligned), for kProtectHitCells
  Status validate() const;
};

// log p/(1-p) − log p0/(1-p0).
double LogOddsRelativeToPrior(double p, double prior);

// One beam's values into cells[0..n): radial cell i covers ]i, i+1] * range_cell_m,
// hit at range_m with range noise sigma_m (> 0; ignored by kIdeal). Every cell is
// written. Precondition (checked): options valid, range_m finite and >= 0, n >= 1.
void FillKinectBeam(double range_m, double sigma_m, const KinectModelOptions& options, std::span<float> cells);

struct KinectModelStats {
  ModelBuildStats beams;
  int64_t cells_protected = 0;  // free values zeroed by the overlapping-cell rule
};

// The polar model of one depth scan: radial cells of range_cell_m from 0 to the
// scan's max range. Beams as in BuildDiracModel: NaN, negative or below the scan's
// min range are invalid (no update); >= max range is no return (options.no_return);
// others hit. The range noise of beam b is KinectDepthSigma(r cos θ_b) / cos θ_b
// (Table 5.1 is noise on depth z = r cos θ; the ray stretches it by 1/cos θ).
// kInconsistent when the range count does not match the geometry.
Expected<PolarModel> BuildKinectModel(const LaserScan& scan, const KinectModelOptions& options,
                                      KinectModelStats* stats = nullptr);

struct CellIndex {
  int64_t ix = 0;
  int64_t iy = 0;
  bool operator==(const CellIndex& o) const { return ix == o.ix && iy == o.iy; }
  bool operator<(const CellIndex& o) const { return iy != o.iy ? iy < o.iy : ix < o.ix; }
};

// World cells (grid_cell_m, world-aligned as core/WorldGrid.h) holding a hit of the
// scan (a range in [min, max[ seen from T_world_vehicle * T_vehicle_sensor), sorted,
// without duplicates. Precondition (checked): grid_cell_m > 0, ranges match geometry.
std::vector<CellIndex> ScanHitCells(const LaserScan& scan, double grid_cell_m);

// Algorithm 2 on one scan's Cartesian updates, laid out as fusion's GridPatch
// (values[(iy − min_y) · width + (ix − min_x)] over region): every hit cell inside
// region gets at least occupied_log_odds, whatever free evidence neighbouring beams
// left there. Returns how many cells it raised. Precondition (checked): values
// has region's size.
int64_t ApplyOverlappingCellRule(std::span<const CellIndex> hit_cells, float occupied_log_odds,
                                 const CellBounds& region, std::span<float> values);

}  // namespace tessera
