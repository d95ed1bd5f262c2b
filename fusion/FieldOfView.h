#pragma once
// What a sensor's beams cover, as one angular sector in the sensor frame: what a
// map of the fleet draws (the gateway's /api/status, docs/gateway.md). Beams may be
// listed clockwise (a negative angle increment); the sector is always the
// counter-clockwise one, from its first edge over its span.
#include "core/PolarModel.h"

namespace tessera {

struct FieldOfView {
  double first_angle_rad = 0.0;  // the sector's clockwise edge, sensor frame
  double span_rad = 0.0;         // counter-clockwise from first_angle_rad, in [0, 2 pi]
};

// From the first beam's centre to the last's, widened by half a beam's aperture at
// each edge (what the outer beams still see), at most a full turn.
FieldOfView FieldOfViewOf(const BeamGeometry& beams);

}  // namespace tessera
