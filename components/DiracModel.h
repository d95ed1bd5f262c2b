#pragma once
// The Dirac inverse sensor model of docs/models.md §2 (paper 000, eq. 7-8) with the
// error model (eq. 9-11), in closed form. With a Dirac elementary model a beam's
// log-ratio takes only three values: l_emp before the hit, l_occ at it, 0 behind it,
// so a scan costs O(beams) plus filling the cells. The general evaluation over any
// elementary model lives in TelemetricModel; tests check the two agree.
#include <cstdint>

#include "components/LaserScan.h"
#include "core/Expected.h"
#include "core/PolarModel.h"

namespace tessera {

// What to do with a beam that saw nothing up to the sensor's maximum.
enum class NoReturnPolicy {
  kDiscard,   // unknown: no update (glass, open sky and dropouts are not evidence of free space)
  kNoImpact,  // the model's "no impact" reading: every cell of the beam is updated as empty
};

struct DiracModelOptions {
  double prior_empty = 0.999;   // u: prior probability that a radial cell is EMPTY
  double p_on = 0.95;           // probability that a reading is correct (error model)
  double range_cell_m = 0.05;   // radial cell size of the published model
  NoReturnPolicy no_return = NoReturnPolicy::kDiscard;
  Status validate() const;
};

struct DiracBeamValues {
  double log_odds_before_hit;  // cells p < z (between sensor and hit)
  double log_odds_at_hit;      // cell p = z
};

// Closed form for a reading in radial cell z (1-based) of n cells; eq. 7-8 with
// P'(Z|O) = p_on P(Z|O) + (1 - p_on)/(n + 1). Computed in log space (u^z underflows).
DiracBeamValues DiracLogOdds(int z, int n, double prior_empty, double p_on);
// Log-ratio of every cell for the "no impact" reading.
double DiracNoImpactLogOdds(int n, double prior_empty, double p_on);

struct ModelBuildStats {
  int beams_hit = 0;
  int beams_no_return = 0;
  int beams_invalid = 0;  // NaN, infinite, negative or below the minimum range
};

// Builds the polar model of one scan. Fails (kInconsistent) when the number of
// ranges does not match the declared geometry; invalid single readings are
// dropped and counted in stats.
Expected<PolarModel> BuildDiracModel(const LaserScan& scan, const DiracModelOptions& options,
                                     ModelBuildStats* stats = nullptr);

}  // namespace tessera
