#include "dds/SensorConnection.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

namespace tessera {

Status SensorConnectionOptions::validate() const {
  if (!std::isfinite(publisher.wait_match_s) || publisher.wait_match_s < 0.0)
    return MakeError(ErrorKind::kInvalidArgument, "wait_match_s must be a finite number >= 0 (s)");
  if (!std::isfinite(rehandshake_after_s) || !(rehandshake_after_s > 0.0))
    return MakeError(ErrorKind::kInvalidArgument, "rehandshake_after_s must be a finite number > 0 (s)");
  return OkStatus();
}

Expected<std::unique_ptr<SensorConnection>> SensorConnection::Create(const DdsOptions& dds,
                                                                     const SensorConnectionOptions& options,
                                                                     std::stop_token stop) {
  return Create([&dds](int) { return DdsContext::Create(dds); }, options, std::move(stop));
}

Expected<std::unique_ptr<SensorConnection>> SensorConnection::Create(const ContextFactory& make_context,
                                                                     const SensorConnectionOptions& o,
                                                                     std::stop_token stop) {
  if (auto s = o.validate(); !s) return s.error();
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(o.publisher.wait_match_s));
  auto seconds_left = [&] { return std::chrono::duration<double>(deadline - Clock::now()).count(); };
  std::unique_ptr<SensorConnection> c(new SensorConnection());
  bool matched = false;
  for (int attempt = 1;; ++attempt) {
    auto ctx = make_context(attempt);
    if (!ctx) return ctx.error();
    c->context_ = std::move(*ctx);
    auto pub = SensorModelPublisher::Open(*c->context_, o.publisher, stop);
    if (!pub) return pub.error();
    c->publisher_ = std::move(*pub);
    // The last participant waits out what is left: replacing it with less than one
    // rehandshake_after_s to go would only cut its own handshake short.
    const double left_s = std::max(0.0, seconds_left());
    const bool may_replace = c->context_->secured() && left_s > o.rehandshake_after_s;
    matched = c->publisher_->waitForReader(may_replace ? o.rehandshake_after_s : left_s);
    if (matched || !may_replace || stop.stop_requested()) break;
    const std::string which = o.publisher.wait_match_count == 1
                                  ? std::string("no fusion")
                                  : "fewer than " + std::to_string(o.publisher.wait_match_count) + " fusion processes";
    std::fprintf(stderr,
                 "tessera %s %s: attempt %d: %s matched within %g s under DDS Security: re-creating the "
                 "participant for a fresh authentication handshake\n",
                 o.publisher.role.c_str(), o.publisher.sensor_id.c_str(), attempt, which.c_str(),
                 o.rehandshake_after_s);
    ++c->recreations_;
    // The writer goes before its participant, as in the destructor.
    c->publisher_.reset();
    c->context_.reset();
  }
  c->publisher_->reportStart(matched);
  return c;
}

}  // namespace tessera
