#include "components/CarmenLogReplay.h"

#include <chrono>
#include <cstdio>
#include <optional>


namespace tessera {
namespace {

std::chrono::steady_clock::duration Seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

Status RunCarmenLogReplay(const CarmenLogReplayOptions& o, LaserPipeline& pub, std::stop_token stop) {
  const char* id = pub.sensorId().c_str();
  auto reader = CarmenLogReader::Open(o.log_path, o.reader, stop);
  if (!reader) return reader.error();
  char pace[96] = "at the recorded rate";
  if (o.replay == ReplayMode::kFast && o.replay_max_hz > 0.0)
    std::snprintf(pace, sizeof pace, "as fast as fusion takes it, at most %.1f scans/s", o.replay_max_hz);
  else if (o.replay == ReplayMode::kFast)
    std::snprintf(pace, sizeof pace, "as fast as fusion takes it");
  std::fprintf(stderr, "tessera laser %s: replaying %s (%s)\n", id, o.log_path.c_str(), pace);
  if (reader->detectedNoReturnCode())
    std::fprintf(stderr, "tessera laser %s: %s: no-return code %.6g m detected (a value above every other reading "
                 "that recurs exactly in many scans); readings equal to it are no return\n",
                 id, o.log_path.c_str(), *reader->detectedNoReturnCode());
  std::optional<double> first_stamp;
  const auto wall0 = std::chrono::steady_clock::now();
  // replay_max_hz: scans past the skipped ones, and the time of the first of them
  // (skipping takes a while in a long log; the cap's clock starts after it).
  int64_t paced = 0;
  std::chrono::steady_clock::time_point pace0;
  uint64_t errors_reported = 0;
  int64_t skipped = 0;
  bool reached_end = false;
  while (!stop.stop_requested() && (o.max_scans == 0 || static_cast<int64_t>(pub.published()) < o.max_scans)) {
    std::optional<CarmenScan> s = reader->nextScan(stop);
    for (; errors_reported < reader->errors().size(); ++errors_reported)
      std::fprintf(stderr, "tessera laser %s: %s: %s\n", id, o.log_path.c_str(),
                   reader->errors()[errors_reported].error.ToString().c_str());
    if (!s) {
      reached_end = !reader->stopped();
      break;
    }
    if (skipped < o.skip_scans) {  // before the recorded-rate clock starts: resuming goes on at once
      ++skipped;
      continue;
    }
    if (o.replay == ReplayMode::kRecorded) {
      if (!first_stamp) first_stamp = s->scan.stamp_s;
      pub.sleepUntil(wall0 + Seconds(s->scan.stamp_s - *first_stamp));
    } else if (o.replay_max_hz > 0.0) {
      // Scan k no earlier than k / max_hz s after the first: never faster than the
      // cap on average; below it, back-pressure paces the replay as without a cap.
      if (paced == 0) pace0 = std::chrono::steady_clock::now();
      pub.sleepUntil(pace0 + Seconds(static_cast<double>(paced) / o.replay_max_hz));
      ++paced;
    }
    // Fast replay is paced by back-pressure: the write blocks while fusion's queue is full.
    pub.publish(s->scan);
  }
  if (reader->readError()) std::fprintf(stderr, "tessera laser %s: %s\n", id, reader->readError()->ToString().c_str());
  const CarmenStats& st = reader->stats();
  std::fprintf(stderr,
               "tessera laser %s: log %s: %llu lines, %llu scans (%lld skipped), %llu malformed, %llu bad_beams, "
               "%llu no_return_sentinel\n",
               id, stop.stop_requested() && !reached_end ? "stopped" : "done",
               static_cast<unsigned long long>(st.lines),
               static_cast<unsigned long long>(st.scans), static_cast<long long>(skipped),
               static_cast<unsigned long long>(st.malformed), static_cast<unsigned long long>(st.bad_beams),
               static_cast<unsigned long long>(st.no_return_sentinel));
  return OkStatus();
}

}  // namespace tessera
