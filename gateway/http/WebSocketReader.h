#pragma once
// What a /ws client may send, read by the server itself from the connection's
// socket. civetweb 1.15 reads a client's frame whole before any handler sees it:
// it allocates the length the frame's head announces (up to 2 GiB) and fills it
// from the socket, with no option to cap it and no hook between the head and the
// payload. The viewer sends nothing the server reads, so each frame's head is
// checked here before its payload is read, and the connection is closed on:
//   - a frame announcing more than kMaxClientFrameBytes (close 1009);
//   - an unmasked frame, reserved bits set (no extension is negotiated), an
//     opcode RFC 6455 does not define, a control frame that is fragmented or
//     longer than 125 bytes, a continuation outside a message or a new message
//     inside one (close 1002).
// Data frames within the cap are read into a fixed buffer and ignored; a ping is
// answered with a pong carrying its payload; a close is answered with a close.
// Memory per client stays at the buffer, whatever the client sends.
#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>

namespace tessera::http {

class WebSocketReader {
 public:
  static constexpr size_t kMaxClientFrameBytes = 4096;

  enum class End {
    kClientClosed,   // the client sent a close (answered)
    kPeerGone,       // the socket closed or failed
    kStopped,        // the server is stopping (close 1001 sent)
    kIdle,           // nothing from the client for 3 ping intervals, or a frame cut short
    kTooLarge,       // a frame over kMaxClientFrameBytes (close 1009 sent)
    kProtocolError,  // against RFC 6455 as above (close 1002 sent)
  };
  static bool IsRefusal(End e) { return e == End::kTooLarge || e == End::kProtocolError; }

  // Sends one frame to the client (a server frame, unmasked); > 0 on success.
  using WriteFrame = std::function<int(int opcode, const char* data, size_t length)>;

  // `fd`: the connection's socket, read only here. `stop` is polled every 100 ms.
  // After `ping_interval` without a frame from the client a ping goes out; a frame
  // begun must be whole within it.
  WebSocketReader(int fd, const std::atomic<bool>& stop, std::chrono::milliseconds ping_interval, WriteFrame write)
      : fd_(fd), stop_(stop), ping_interval_(ping_interval), write_(std::move(write)) {}

  // Reads frames until the connection ends; why it ended.
  End run();

 private:
  enum class Got { kOk, kGone, kStopped, kTimedOut };
  // Exactly n bytes; waits for the first byte at most `first_wait`, the rest at
  // most ping_interval_.
  Got readExact(unsigned char* out, size_t n, std::chrono::milliseconds first_wait);
  End closeWith(End why, int code);

  const int fd_;
  const std::atomic<bool>& stop_;
  const std::chrono::milliseconds ping_interval_;
  const WriteFrame write_;
};

}  // namespace tessera::http
