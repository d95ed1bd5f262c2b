#pragma once
// `tessera laser --source log`: a CARMEN log (components/CarmenLogReader.h) replayed
// at its recorded rate, or fast (paced by fusion's back-pressure), optionally capped.
#include <cstdint>
#include <stop_token>
#include <string>

#include "components/CarmenLogReader.h"
#include "components/LaserPipeline.h"
#include "components/ReplayMode.h"
#include "core/Expected.h"

namespace tessera {

struct CarmenLogReplayOptions {
  std::string log_path;
  CarmenReaderOptions reader;  // no-return rule, line and reading limits
  ReplayMode replay = ReplayMode::kRecorded;
  int64_t max_scans = 0;  // published scans; 0: no limit
  // Scans of the log read and not published before the first one that is (resuming
  // a replay after a crash: fusion's samples_fused says how many it fused).
  int64_t skip_scans = 0;
  // Fast replay: at most this many scans per second (0: no cap). Still lossless and
  // paced by fusion below the cap; a replay that must last a while (a crash test that
  // kills a process mid-replay) sets it, since uncapped it ends in under a second.
  double replay_max_hz = 0.0;
};

// Replays to the end of the log, max_scans or a stop (seen within a line too: the
// reader checks it at every read chunk), reporting the log's bad lines and bad beams
// as they come and a summary at the end (lines, scans, malformed, bad_beams,
// no_return_sentinel). Errors: the options, or the log could not be opened.
Status RunCarmenLogReplay(const CarmenLogReplayOptions& options, LaserPipeline& pipeline, std::stop_token stop);

}  // namespace tessera
