#include "gateway/http/WebSocketReader.h"

#include <poll.h>
#include <sys/socket.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdint>

namespace tessera::http {

namespace {

using Clock = std::chrono::steady_clock;

// RFC 6455 section 5.2.
constexpr int kContinuation = 0x0, kText = 0x1, kBinary = 0x2, kClose = 0x8, kPing = 0x9, kPong = 0xa;
constexpr int kGoingAway = 1001, kProtocolError = 1002, kTooBig = 1009;
constexpr int kUnansweredPings = 3;
constexpr std::chrono::milliseconds kStopPoll{100};

}  // namespace

WebSocketReader::Got WebSocketReader::readExact(unsigned char* out, size_t n, std::chrono::milliseconds first_wait) {
  auto deadline = Clock::now() + first_wait;
  size_t got = 0;
  while (got < n) {
    if (stop_) return Got::kStopped;
    const auto now = Clock::now();
    if (now >= deadline) return Got::kTimedOut;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now);
    pollfd p{fd_, POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::min(left, kStopPoll).count()) + 1);
    if (ready < 0 && errno != EINTR) return Got::kGone;
    if (ready <= 0) continue;
    const ssize_t r = ::recv(fd_, out + got, n - got, 0);
    if (r == 0) return Got::kGone;
    if (r < 0) {
      if (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK) continue;
      return Got::kGone;
    }
    if (got == 0) deadline = Clock::now() + ping_interval_;  // begun: the rest within one interval
    got += static_cast<size_t>(r);
  }
  return Got::kOk;
}

WebSocketReader::End WebSocketReader::closeWith(End why, int code) {
  const char payload[2] = {static_cast<char>(code >> 8), static_cast<char>(code & 0xff)};
  write_(kClose, payload, sizeof payload);
  return why;
}

WebSocketReader::End WebSocketReader::run() {
  std::array<unsigned char, kMaxClientFrameBytes> payload{};
  bool in_message = false;  // a text or binary message begun and not finished
  int unanswered = 0;
  while (true) {
    unsigned char head[2];
    switch (readExact(head, 1, ping_interval_)) {
      case Got::kOk: break;
      case Got::kGone: return End::kPeerGone;
      case Got::kStopped: return closeWith(End::kStopped, kGoingAway);
      case Got::kTimedOut:
        if (++unanswered > kUnansweredPings) return closeWith(End::kIdle, kGoingAway);
        if (write_(kPing, "", 0) <= 0) return End::kPeerGone;
        continue;
    }
    switch (readExact(head + 1, 1, ping_interval_)) {
      case Got::kOk: break;
      case Got::kGone: return End::kPeerGone;
      case Got::kStopped: return closeWith(End::kStopped, kGoingAway);
      case Got::kTimedOut: return closeWith(End::kIdle, kGoingAway);
    }
    unanswered = 0;
    const bool fin = (head[0] & 0x80) != 0;
    const int rsv = head[0] & 0x70;
    const int opcode = head[0] & 0x0f;
    const bool masked = (head[1] & 0x80) != 0;
    uint64_t length = head[1] & 0x7f;
    const bool control = (opcode & 0x8) != 0;
    const bool known = opcode == kContinuation || opcode == kText || opcode == kBinary || opcode == kClose ||
                       opcode == kPing || opcode == kPong;
    if (rsv != 0 || !known || !masked) return closeWith(End::kProtocolError, kProtocolError);
    if (control && (!fin || length > 125)) return closeWith(End::kProtocolError, kProtocolError);
    if ((opcode == kContinuation && !in_message) || ((opcode == kText || opcode == kBinary) && in_message))
      return closeWith(End::kProtocolError, kProtocolError);
    // The extended length, then the cap: decided on the head alone.
    if (length >= 126) {
      unsigned char ext[8];
      const size_t n = length == 126 ? 2 : 8;
      const Got g = readExact(ext, n, ping_interval_);
      if (g == Got::kGone) return End::kPeerGone;
      if (g == Got::kStopped) return closeWith(End::kStopped, kGoingAway);
      if (g == Got::kTimedOut) return closeWith(End::kIdle, kGoingAway);
      length = 0;
      for (size_t i = 0; i < n; ++i) length = (length << 8) | ext[i];
    }
    if (length > kMaxClientFrameBytes) return closeWith(End::kTooLarge, kTooBig);
    unsigned char mask[4];
    Got g = readExact(mask, sizeof mask, ping_interval_);
    if (g == Got::kOk && length > 0) g = readExact(payload.data(), static_cast<size_t>(length), ping_interval_);
    if (g == Got::kGone) return End::kPeerGone;
    if (g == Got::kStopped) return closeWith(End::kStopped, kGoingAway);
    if (g == Got::kTimedOut) return closeWith(End::kIdle, kGoingAway);
    for (size_t i = 0; i < length; ++i) payload[i] ^= mask[i % 4];
    const char* data = reinterpret_cast<const char*>(payload.data());
    switch (opcode) {
      case kClose:
        // Echo the client's status code (RFC 6455 section 5.5.1), and end.
        write_(kClose, data, length >= 2 ? 2 : 0);
        return End::kClientClosed;
      case kPing:
        if (write_(kPong, data, static_cast<size_t>(length)) <= 0) return End::kPeerGone;
        break;
      case kPong:
        break;
      default:  // data: read and ignored
        in_message = !fin;
        break;
    }
  }
}

}  // namespace tessera::http
