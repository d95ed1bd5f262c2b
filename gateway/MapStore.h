#pragma once
// The persisted world map (docs/persistence.md): one file, written atomically.
//
// File format (little-endian), "TWMF" version 2:
//   magic "TWMF" | u32 format version (2) | i64 saved_unix_ns | 4 x i64 observed
//   bounds (min_x, min_y, max_x, max_y, cells) | u32 session count (<= 64) | per
//   session: u64 session_id, u64 last_sequence | u32 revision tracking (0 off, 1 on)
//   | u64 seed session_id | u32 chunk revision count | per chunk, sorted by (cy, cx):
//   i32 cx, i32 cy, u64 revision | u64 wavelet length | the WaveletMap::serialize()
//   bytes (with their own CRC) | u32 CRC-32 of all before.
// Version 1 (before the revisions, WorldMap.h ChunkRevisions) is read as tracking off.
//
// Atomic save: the bytes go to PATH.tmp in the same directory, which is fsync'ed,
// renamed over PATH, and the directory fsync'ed: after a crash at any point PATH is
// either the old file or the new one, whole (a leftover PATH.tmp is overwritten by
// the next save and never read).
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <span>
#include <thread>
#include <string>
#include <vector>

#include "core/Expected.h"
#include "wavelet/WaveletMap.h"
#include "gateway/WorldMap.h"

namespace tessera {

struct MapFileContents {
  int64_t saved_unix_ns = 0;
  CellBounds bounds;
  std::vector<SessionSequence> sessions;
  ChunkRevisions chunk_revisions;
  WaveletMap map;
};

// Header + payload, as written to the file.
std::vector<uint8_t> EncodeMapFile(const WorldMapSnapshot& snapshot, int64_t saved_unix_ns);
// Validates everything (magic, version, sizes, CRC, the wavelet payload through
// WaveletMap::Deserialize, bounds and sessions); kParse / kInconsistent /
// kOutOfRange on malformed bytes, never a crash.
Expected<MapFileContents> DecodeMapFile(std::span<const uint8_t> bytes);

struct MapStoreOptions {
  std::string path;                          // the map file; its directory must exist
  uint64_t max_file_bytes = uint64_t{1} << 30;  // a larger file is refused on load (1 GiB)
  Status validate() const;
};

class MapStore {
 public:
  explicit MapStore(MapStoreOptions options);  // TESSERA_CHECKs options.validate()

  const std::string& path() const { return options_.path; }
  std::string tempPath() const { return options_.path + ".tmp"; }

  // Writes `bytes` atomically (see above). kIo with the failing step and errno text;
  // kOutOfRange when bytes exceed max_file_bytes (it could not be loaded again).
  Status save(std::span<const uint8_t> bytes) const;
  // The file's bytes. kIo with "not found" when there is no file (NotFound() tells),
  // kOutOfRange when it is larger than max_file_bytes (it is not read).
  Expected<std::vector<uint8_t>> read() const;
  static bool NotFound(const Error& e);
  // Renames the file aside to PATH.corrupt-<unix seconds> (a bad file is kept for
  // inspection, never overwritten); returns the new path.
  Expected<std::string> setAside(int64_t unix_s) const;

 private:
  MapStoreOptions options_;
};

// Loads the map file into `map` at start, as the gateway does: no file -> "absent";
// a file that cannot be used (unreadable, too large, malformed, or refused by
// WorldMap::restore) is renamed aside (PATH.corrupt-<now_unix_s>) and the map stays
// empty -> "refused" with "error" (and "set_aside_as" or "set_aside_error");
// otherwise "loaded" with "bytes", "saved_unix_ns", "sessions" (and "saved_in_future":
// true when saved more than a day after now_unix_s: loaded all the same). The report (also
// what the map's status shows under world_map.load) is returned for the caller to log.
nlohmann::json LoadMapFile(const MapStore& store, WorldMap& map, int64_t now_unix_s);

// Saves a WorldMap periodically on a thread of its own: when the map's version moved,
// it takes a snapshot under the map's read lock (serialize: milliseconds) and writes
// it outside any lock, then records the result in the map's status. stop() (or the
// destructor) ends the thread and saves once more, so a clean shutdown loses nothing.
// What a SIGKILL can lose: the updates since the last save, i.e. at most one period
// plus the time a save takes (docs/persistence.md).
class MapSaver {
 public:
  // `saved_version`: the map version the file already holds (after a load), so an
  // unchanged map is not rewritten at once.
  MapSaver(WorldMap& map, const MapStore& store, double period_s, uint64_t saved_version);
  ~MapSaver();
  MapSaver(const MapSaver&) = delete;
  MapSaver& operator=(const MapSaver&) = delete;

  void stop();
  // Saves now if the map changed since the last save (also what the thread does).
  Status saveIfChanged();

 private:
  void run();
  WorldMap& map_;
  const MapStore& store_;
  const double period_s_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::mutex save_mu_;  // one save at a time (the thread, stop())
  uint64_t saved_version_;
  std::thread thread_;
};

}  // namespace tessera
