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
// Atomic save: the bytes go to a new file PATH.tmp-<random> in the same directory,
// created exclusively (O_CREAT | O_EXCL | O_NOFOLLOW: whatever someone placed at that
// name, a link or a FIFO, is neither followed nor opened), fsync'ed, renamed over
// PATH, and the directory fsync'ed: after a crash at any point PATH is either the old
// file or the new one, whole. A save that fails removes its temporary file; one left
// by a crash is never read, and the next start removes it (removeLeftoverTemps).
//
// Only regular files: a load opens PATH without following a link and without
// blocking (a FIFO), and refuses anything else (a FIFO, a directory, a device, a
// link) without moving it; a save never replaces it.
#include <sys/types.h>

#include <condition_variable>
#include <cstdint>
#include <functional>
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

// The two file-system calls whose failures matter most to a save, replaceable so that
// a test can fail them as a full disk (write: ENOSPC) or a read-only directory
// (rename: EROFS) would, deterministically and without root. Empty: ::write, ::rename.
struct MapStoreFileOps {
  std::function<ssize_t(int fd, const void* data, size_t n)> write;
  std::function<int(const char* from, const char* to)> rename;
};

struct MapStoreOptions {
  std::string path;                          // the map file; its directory must exist
  uint64_t max_file_bytes = uint64_t{1} << 30;  // a larger file is refused on load (1 GiB)
  MapStoreFileOps file_ops{};                // tests only
  Status validate() const;
};

class MapStore {
 public:
  explicit MapStore(MapStoreOptions options);  // TESSERA_CHECKs options.validate()

  const std::string& path() const { return options_.path; }
  // What the names of the temporary files of a save begin with.
  std::string tempPrefix() const { return options_.path + ".tmp-"; }

  // Writes `bytes` atomically (see above). kIo with the failing step and errno text;
  // kIo too when PATH is there but not a regular file, or was refused and kept in
  // place (keepRefusedInPlace); kOutOfRange when bytes exceed max_file_bytes (it could
  // not be loaded again).
  Status save(std::span<const uint8_t> bytes) const;
  // The file's bytes. kIo with "not found" when there is no file (NotFound() tells),
  // kIo "not a regular file" for anything else there (never opened in a way that
  // blocks), kOutOfRange when it is larger than max_file_bytes (it is not read).
  Expected<std::vector<uint8_t>> read() const;
  static bool NotFound(const Error& e);
  // Renames the file aside to PATH.corrupt-<unix seconds> (a bad file is kept for
  // inspection, never overwritten); returns the new path. Only a regular file is
  // moved: a FIFO or a device someone named as the map file stays where it is.
  Expected<std::string> setAside(int64_t unix_s) const;
  // From now on save() refuses: PATH was refused and could not be set aside, and a
  // save would replace it (`why`: the refusal and the set-aside's error). Called
  // before any save starts (LoadMapFile, before the MapSaver).
  void keepRefusedInPlace(std::string why) { refused_in_place_ = std::move(why); }
  bool keepsRefusedInPlace() const { return !refused_in_place_.empty(); }
  // Removes the temporary files that saves killed mid-way left (regular files named
  // tempPrefix()*, and PATH.tmp of older versions); returns how many.
  size_t removeLeftoverTemps() const;

 private:
  MapStoreOptions options_;
  std::string refused_in_place_;
};

// Loads the map file into `map` at start, as the gateway does (after removing the
// temporary files of interrupted saves: "leftovers_removed"): no file -> "absent";
// a file that cannot be used (unreadable, too large, malformed, not a regular file,
// or refused by WorldMap::restore) is renamed aside (PATH.corrupt-<now_unix_s>) and
// the map stays empty -> "refused" with "error" and "set_aside_as"; when it cannot be
// set aside (a read-only directory; not a regular file), "set_aside_error" and
// "left_in_place": true, and the store refuses every save (keepRefusedInPlace): the
// gateway then does not start (docs/persistence.md);
// otherwise "loaded" with "bytes", "saved_unix_ns", "sessions" (and "saved_in_future":
// true when saved more than a day after now_unix_s: loaded all the same). The report (also
// what the map's status shows under map.load) is returned for the caller to log.
nlohmann::json LoadMapFile(MapStore& store, WorldMap& map, int64_t now_unix_s);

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
