#include "gateway/MapStore.h"

#include <zlib.h>

#include <fcntl.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "core/Check.h"

namespace tessera {

namespace {
constexpr char kMagic[4] = {'T', 'W', 'M', 'F'};
constexpr uint32_t kFormatVersion = 2;
constexpr uint32_t kFormatVersionWithoutRevisions = 1;
// One per chunk the map holds, at most: 2^24 chunks are 6.9e10 cells, far beyond a
// map that fits in the file's 1 GiB bound; a count above it is damage.
constexpr uint32_t kMaxChunkRevisions = uint32_t{1} << 24;
constexpr size_t kFixedHeaderBytes = 4 + 4 + 8 + 4 * 8 + 4;  // up to the session count
constexpr uint32_t kMaxSessions = WorldMap::kMaxSessions;

// CRC-32 (IEEE 802.3) from zlib, already a dependency (libpng's).
uint32_t Crc32(const uint8_t* p, size_t n) { return static_cast<uint32_t>(crc32_z(0, p, n)); }

template <class T>
void Put(std::vector<uint8_t>& out, T v) {
  using U = std::make_unsigned_t<T>;
  const U u = static_cast<U>(v);
  for (size_t i = 0; i < sizeof(T); ++i) out.push_back(static_cast<uint8_t>(u >> (8 * i)));
}

struct Reader {
  std::span<const uint8_t> b;
  size_t at = 0;
  template <class T>
  bool get(T& v) {
    if (b.size() - at < sizeof(T)) return false;
    std::make_unsigned_t<T> u = 0;
    for (size_t i = 0; i < sizeof(T); ++i) u |= static_cast<std::make_unsigned_t<T>>(b[at + i]) << (8 * i);
    v = static_cast<T>(u);
    at += sizeof(T);
    return true;
  }
};

Error IoError(const std::string& what, const std::string& path) {
  return MakeError(ErrorKind::kIo, what + " " + path + ": " + std::strerror(errno));
}
Error Bad(ErrorKind k, const std::string& what) { return MakeError(k, "map file: " + what); }

// write() until done (it may write less than asked).
bool WriteAll(const MapStoreFileOps& ops, int fd, const uint8_t* p, size_t n) {
  while (n > 0) {
    const ssize_t w = ops.write ? ops.write(fd, p, n) : ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    if (w == 0) {  // no progress and no error: give up rather than spin
      errno = EIO;
      return false;
    }
    p += w;
    n -= static_cast<size_t>(w);
  }
  return true;
}

int Rename(const MapStoreFileOps& ops, const std::string& from, const std::string& to) {
  return ops.rename ? ops.rename(from.c_str(), to.c_str()) : ::rename(from.c_str(), to.c_str());
}
}  // namespace

std::vector<uint8_t> EncodeMapFile(const WorldMapSnapshot& s, int64_t saved_unix_ns) {
  std::vector<uint8_t> out;
  out.reserve(kFixedHeaderBytes + s.sessions.size() * 16 + 16 + s.chunk_revisions.revisions.size() * 16 + 8 +
              s.wavelet.size() + 4);
  for (char c : kMagic) out.push_back(static_cast<uint8_t>(c));  // (insert() trips a GCC 12 false -Wstringop-overflow)
  Put<uint32_t>(out, kFormatVersion);
  Put<int64_t>(out, saved_unix_ns);
  Put<int64_t>(out, s.bounds.min_x);
  Put<int64_t>(out, s.bounds.min_y);
  Put<int64_t>(out, s.bounds.max_x);
  Put<int64_t>(out, s.bounds.max_y);
  Put<uint32_t>(out, static_cast<uint32_t>(s.sessions.size()));
  for (const SessionSequence& q : s.sessions) {
    Put<uint64_t>(out, q.session_id);
    Put<uint64_t>(out, q.last_sequence);
  }
  const ChunkRevisions& cr = s.chunk_revisions;
  Put<uint32_t>(out, cr.tracking == RevisionTracking::kTracking ? 1u : 0u);
  Put<uint64_t>(out, cr.session_id);
  Put<uint32_t>(out, static_cast<uint32_t>(cr.revisions.size()));
  for (const auto& [key, revision] : cr.revisions) {
    Put<int32_t>(out, key.cx);
    Put<int32_t>(out, key.cy);
    Put<uint64_t>(out, revision);
  }
  Put<uint64_t>(out, s.wavelet.size());
  out.insert(out.end(), s.wavelet.begin(), s.wavelet.end());
  Put<uint32_t>(out, Crc32(out.data(), out.size()));
  return out;
}

Expected<MapFileContents> DecodeMapFile(std::span<const uint8_t> bytes) {
  if (bytes.size() < kFixedHeaderBytes + 8 + 4)
    return Bad(ErrorKind::kParse, "truncated (" + std::to_string(bytes.size()) + " bytes)");
  if (std::memcmp(bytes.data(), kMagic, 4) != 0) return Bad(ErrorKind::kParse, "not a Tessera map file (magic)");
  // The CRC first: any damage is reported as such rather than as whatever field it hit.
  Reader crc_reader{bytes, bytes.size() - 4};
  uint32_t crc = 0;
  (void)crc_reader.get(crc);
  if (Crc32(bytes.data(), bytes.size() - 4) != crc) return Bad(ErrorKind::kInconsistent, "checksum mismatch (damaged or truncated)");
  Reader r{bytes.first(bytes.size() - 4), 4};
  uint32_t version = 0, sessions = 0;
  MapFileContents c{0, {}, {}, {}, WaveletMap()};
  (void)r.get(version);
  if (version != kFormatVersion && version != kFormatVersionWithoutRevisions)
    return Bad(ErrorKind::kParse, "format version " + std::to_string(version) + ", expected 1 or 2");
  (void)r.get(c.saved_unix_ns);
  // EncodeMapFile writes the wall clock: before 1970 is no clock at all.
  if (c.saved_unix_ns < 0)
    return Bad(ErrorKind::kOutOfRange, "negative saved_unix_ns " + std::to_string(c.saved_unix_ns));
  (void)r.get(c.bounds.min_x);
  (void)r.get(c.bounds.min_y);
  (void)r.get(c.bounds.max_x);
  (void)r.get(c.bounds.max_y);
  (void)r.get(sessions);
  if (c.bounds.empty()) c.bounds = {};  // WorldMap::restore checks them against the map
  if (sessions > kMaxSessions)
    return Bad(ErrorKind::kOutOfRange, std::to_string(sessions) + " sessions, at most " + std::to_string(kMaxSessions));
  for (uint32_t i = 0; i < sessions; ++i) {
    SessionSequence q;
    if (!r.get(q.session_id) || !r.get(q.last_sequence)) return Bad(ErrorKind::kParse, "truncated in the sessions");
    if (q.session_id == 0) return Bad(ErrorKind::kInconsistent, "session id 0");
    for (const SessionSequence& p : c.sessions)
      if (p.session_id == q.session_id) return Bad(ErrorKind::kInconsistent, "a session appears twice");
    c.sessions.push_back(q);
  }
  if (version >= kFormatVersion) {
    uint32_t tracking = 0, count = 0;
    ChunkRevisions& cr = c.chunk_revisions;
    if (!r.get(tracking) || !r.get(cr.session_id) || !r.get(count))
      return Bad(ErrorKind::kParse, "truncated in the chunk revisions");
    if (tracking > 1) return Bad(ErrorKind::kInconsistent, "revision tracking " + std::to_string(tracking) + ", not 0 or 1");
    cr.tracking = tracking == 1 ? RevisionTracking::kTracking : RevisionTracking::kOff;
    if (count > kMaxChunkRevisions)
      return Bad(ErrorKind::kOutOfRange, std::to_string(count) + " chunk revisions, at most " +
                                             std::to_string(kMaxChunkRevisions));
    if (static_cast<uint64_t>(count) * 16 > r.b.size() - r.at)
      return Bad(ErrorKind::kParse, "truncated in the chunk revisions");
    cr.revisions.reserve(count);
    for (uint32_t i = 0; i < count; ++i) {
      ChunkKey key;
      uint64_t revision = 0;
      (void)r.get(key.cx);  // the size was checked above
      (void)r.get(key.cy);
      (void)r.get(revision);
      if (!cr.revisions.empty() && !(cr.revisions.back().first < key))
        return Bad(ErrorKind::kInconsistent, "chunk revisions not sorted, or a chunk twice");
      cr.revisions.emplace_back(key, revision);
    }
  }
  uint64_t wavelet_bytes = 0;
  if (!r.get(wavelet_bytes)) return Bad(ErrorKind::kParse, "truncated before the map");
  if (wavelet_bytes != r.b.size() - r.at)
    return Bad(ErrorKind::kInconsistent, "the map is said to be " + std::to_string(wavelet_bytes) + " bytes, " +
                                             std::to_string(r.b.size() - r.at) + " follow");
  auto map = WaveletMap::Deserialize(r.b.subspan(r.at));
  if (!map) return Bad(map.error().kind, map.error().message);
  c.map = std::move(*map);
  return c;
}

Status MapStoreOptions::validate() const {
  if (path.empty()) return MakeError(ErrorKind::kInvalidArgument, "map file path is empty");
  if (max_file_bytes < 1024) return MakeError(ErrorKind::kInvalidArgument, "max_file_bytes must be >= 1024");
  return OkStatus();
}

MapStore::MapStore(MapStoreOptions options) : options_(std::move(options)) { TESSERA_CHECK(options_.validate().ok()); }

namespace {
// What is at `mode`, for the messages ("... is a FIFO").
const char* FileKind(mode_t mode) {
  if (S_ISREG(mode)) return "regular file";
  if (S_ISDIR(mode)) return "directory";
  if (S_ISFIFO(mode)) return "FIFO";
  if (S_ISLNK(mode)) return "symbolic link";
  if (S_ISCHR(mode)) return "character device";
  if (S_ISBLK(mode)) return "block device";
  if (S_ISSOCK(mode)) return "socket";
  return "special file";
}
Error NotRegular(const std::string& path, mode_t mode) {
  std::string m = "not a regular file: " + path + " is a " + FileKind(mode);
  if (S_ISLNK(mode)) m += " (give the path of the file itself)";
  return MakeError(ErrorKind::kIo, m);
}

// A name no other save uses: 64 random bits (the kernel's), so that nobody can plant
// something at it beforehand; O_EXCL refuses a name taken all the same.
std::string RandomSuffix() {
  uint64_t r = 0;
  if (::getrandom(&r, sizeof r, 0) != static_cast<ssize_t>(sizeof r)) {
    static std::atomic<uint64_t> counter{0};
    r = static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()) ^
        (static_cast<uint64_t>(::getpid()) << 40) ^ counter.fetch_add(1);
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(r));
  return hex;
}

// The temporary file of a save that failed: removed, so that a full disk gets its
// space back. The errno of the failure is kept for the message.
Error Abandon(const std::string& what, const std::string& tmp, int fd) {
  const Error e = IoError(what, tmp);
  if (fd >= 0) ::close(fd);
  ::unlink(tmp.c_str());
  return e;
}
}  // namespace

Status MapStore::save(std::span<const uint8_t> bytes) const {
  if (bytes.size() > options_.max_file_bytes)
    return MakeError(ErrorKind::kOutOfRange, "map file of " + std::to_string(bytes.size()) + " bytes exceeds the limit of " +
                                                 std::to_string(options_.max_file_bytes));
  if (keepsRefusedInPlace())
    return MakeError(ErrorKind::kIo, "not saving over " + options_.path +
                                         ": it was refused at start and could not be set aside (" + refused_in_place_ +
                                         ")");
  // The rename replaces whatever is at PATH: only ever a map file, never a FIFO, a
  // device or a link that appeared there since the start.
  struct stat at{};
  if (::lstat(options_.path.c_str(), &at) == 0 && !S_ISREG(at.st_mode))
    return MakeError(ErrorKind::kIo, "not saving over " + options_.path + ": " + NotRegular(options_.path, at.st_mode).message);
  std::string tmp;
  int fd = -1;
  for (int attempt = 0; attempt < 8 && fd < 0; ++attempt) {
    tmp = tempPrefix() + RandomSuffix();
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0 && errno != EEXIST) return IoError("cannot create", tmp);
  }
  if (fd < 0) return IoError("cannot create", tmp);
  if (!WriteAll(options_.file_ops, fd, bytes.data(), bytes.size())) return Abandon("cannot write", tmp, fd);
  if (::fsync(fd) != 0) return Abandon("cannot fsync", tmp, fd);
  if (::close(fd) != 0) return Abandon("cannot close", tmp, -1);
  if (Rename(options_.file_ops, tmp, options_.path) != 0) return Abandon("cannot rename over " + options_.path + " from", tmp, -1);
  // The rename is durable once the directory is.
  std::string dir = std::filesystem::path(options_.path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) return IoError("cannot open directory", dir);
  const int rc = ::fsync(dfd);
  const Error e = IoError("cannot fsync directory", dir);
  ::close(dfd);
  if (rc != 0) return e;
  return OkStatus();
}

Expected<std::vector<uint8_t>> MapStore::read() const {
  // Looked at before it is opened: opening a device can do something (a tape
  // rewinds), and a FIFO would block.
  struct stat st{};
  if (::lstat(options_.path.c_str(), &st) != 0) {
    if (errno == ENOENT) return MakeError(ErrorKind::kIo, "not found: " + options_.path);
    return IoError("cannot look at", options_.path);
  }
  if (!S_ISREG(st.st_mode)) return NotRegular(options_.path, st.st_mode);
  // In case it was swapped since: O_NOFOLLOW does not follow a link, O_NONBLOCK does
  // not wait for a FIFO's writer, and fstat tells what was opened.
  const int fd = ::open(options_.path.c_str(), O_RDONLY | O_NONBLOCK | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT) return MakeError(ErrorKind::kIo, "not found: " + options_.path);
    if (errno == ELOOP) return NotRegular(options_.path, S_IFLNK);
    return IoError("cannot open", options_.path);
  }
  if (::fstat(fd, &st) != 0) {
    const Error e = IoError("cannot stat", options_.path);
    ::close(fd);
    return e;
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    return NotRegular(options_.path, st.st_mode);
  }
  if (static_cast<uint64_t>(st.st_size) > options_.max_file_bytes) {
    ::close(fd);
    return MakeError(ErrorKind::kOutOfRange, options_.path + " is " + std::to_string(st.st_size) +
                                                 " bytes, more than the limit of " +
                                                 std::to_string(options_.max_file_bytes));
  }
  std::vector<uint8_t> bytes(static_cast<size_t>(st.st_size));
  size_t at = 0;
  while (at < bytes.size()) {
    const ssize_t n = ::read(fd, bytes.data() + at, bytes.size() - at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    at += static_cast<size_t>(n);
  }
  ::close(fd);
  bytes.resize(at);  // a file that shrank while read is then caught by the CRC
  return bytes;
}

bool MapStore::NotFound(const Error& e) { return e.kind == ErrorKind::kIo && e.message.rfind("not found: ", 0) == 0; }

Expected<std::string> MapStore::setAside(int64_t unix_s) const {
  struct stat st{};
  if (::lstat(options_.path.c_str(), &st) != 0) return IoError("cannot look at", options_.path);
  if (!S_ISREG(st.st_mode))
    return MakeError(ErrorKind::kIo, "not moving " + options_.path + " aside: only a regular file is moved, this is a " +
                                         FileKind(st.st_mode));
  std::string to = options_.path + ".corrupt-" + std::to_string(unix_s);
  std::error_code ec;
  for (int i = 1; std::filesystem::exists(std::filesystem::symlink_status(to, ec)); ++i)
    to = options_.path + ".corrupt-" + std::to_string(unix_s) + "-" + std::to_string(i);
  if (Rename(options_.file_ops, options_.path, to) != 0) return IoError("cannot move aside", options_.path);
  return to;
}

size_t MapStore::removeLeftoverTemps() const {
  const std::filesystem::path map(options_.path);
  const std::filesystem::path dir = map.parent_path().empty() ? std::filesystem::path(".") : map.parent_path();
  const std::string prefix = map.filename().string() + ".tmp-";
  const std::string legacy = map.filename().string() + ".tmp";
  std::vector<std::filesystem::path> leftovers;
  std::error_code ec;
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind(prefix, 0) != 0 && name != legacy) continue;
    // Only what a save makes: a link or a FIFO under such a name is not ours to remove.
    std::error_code sec;
    if (it->symlink_status(sec).type() == std::filesystem::file_type::regular) leftovers.push_back(it->path());
  }
  size_t removed = 0;
  for (const auto& p : leftovers) removed += std::filesystem::remove(p, ec) ? 1 : 0;
  return removed;
}

MapSaver::MapSaver(WorldMap& map, const MapStore& store, double period_s, uint64_t saved_version)
    : map_(map), store_(store), period_s_(period_s), saved_version_(saved_version) {
  TESSERA_CHECK(period_s > 0.0);
  thread_ = std::thread([this] { run(); });
}

MapSaver::~MapSaver() { stop(); }

void MapSaver::stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stop_ && !thread_.joinable()) return;
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  (void)saveIfChanged();
}

void MapSaver::run() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!stop_) {
    cv_.wait_for(lock, std::chrono::duration<double>(period_s_), [this] { return stop_; });
    if (stop_) break;
    lock.unlock();
    (void)saveIfChanged();
    lock.lock();
  }
}

Status MapSaver::saveIfChanged() {
  std::lock_guard<std::mutex> lock(save_mu_);
  if (map_.version() == saved_version_) return OkStatus();
  const auto t0 = std::chrono::steady_clock::now();
  const WorldMapSnapshot snap = map_.snapshot();
  const int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count();
  const std::vector<uint8_t> bytes = EncodeMapFile(snap, now);
  const Status st = store_.save(bytes);
  SaveRecord r;
  r.unix_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
                  .count();
  r.ok = st.ok();
  r.error = st.ok() ? std::string() : st.error().ToString();
  r.version = snap.version;
  r.bytes = bytes.size();
  r.duration_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  map_.recordSave(r);
  if (st.ok()) saved_version_ = snap.version;
  return st;
}

namespace {
constexpr int64_t kFutureSaveSlackS = 24 * 3600;  // clock differences below a day are not worth a flag
}  // namespace

nlohmann::json LoadMapFile(MapStore& store, WorldMap& map, int64_t now_unix_s) {
  nlohmann::json report = {{"path", store.path()}};
  if (const size_t n = store.removeLeftoverTemps(); n > 0) report["leftovers_removed"] = n;
  auto refuse = [&](const Error& e) {
    report["result"] = "refused";
    report["error"] = e.ToString();
    if (auto aside = store.setAside(now_unix_s)) {
      report["set_aside_as"] = *aside;
    } else {
      // Saving would replace the refused file: the store refuses to (and the gateway
      // does not start) until the file is moved away by hand.
      report["set_aside_error"] = aside.error().ToString();
      report["left_in_place"] = true;
      store.keepRefusedInPlace(e.ToString() + "; " + aside.error().ToString());
    }
  };
  auto bytes = store.read();
  if (!bytes) {
    if (MapStore::NotFound(bytes.error())) {
      report["result"] = "absent";
    } else {
      refuse(bytes.error());
    }
  } else if (auto contents = DecodeMapFile(*bytes); !contents) {
    refuse(contents.error());
  } else {
    const int64_t saved_ns = contents->saved_unix_ns;
    const size_t sessions = contents->sessions.size();
    if (auto st = map.restore(std::move(contents->map), contents->sessions, contents->bounds,
                              contents->chunk_revisions);
        !st) {
      refuse(st.error());
    } else {
      report["result"] = "loaded";
      report["bytes"] = bytes->size();
      report["saved_unix_ns"] = saved_ns;
      report["sessions"] = sessions;
      report["chunk_revisions"] = contents->chunk_revisions.revisions.size();
      // Saved "later than now" (this host's clock was set back, or the file came from
      // another host): the map is still what was saved, so it is loaded, and flagged.
      if (saved_ns / 1'000'000'000 > now_unix_s + kFutureSaveSlackS) report["saved_in_future"] = true;
    }
  }
  map.recordLoad(report);
  return report;
}

}  // namespace tessera
