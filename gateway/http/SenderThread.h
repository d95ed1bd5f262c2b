#pragma once
// The end of one WebSocket client's sender thread, for the feeds that give each client
// one (WebSocketFeed, FoxgloveFeed): its `closing` flag set under its mutex, a wake-up,
// then a join, or a detach when the sender is the caller (it may hold the last
// reference to its session, whose end comes here).
#include <thread>

namespace tessera::http {

// Client: has `mu` (a mutex), `cv` (a condition variable), `closing` and `sender`.
template <class Client>
void StopSenderThread(Client& c) {
  {
    std::lock_guard lock(c.mu);
    c.closing = true;
  }
  c.cv.notify_all();
  if (!c.sender.joinable()) return;
  if (c.sender.get_id() == std::this_thread::get_id()) {
    c.sender.detach();
  } else {
    c.sender.join();
  }
}

}  // namespace tessera::http
