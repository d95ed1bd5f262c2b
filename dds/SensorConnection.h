#pragma once
// A sensor process's DDS participant and its tessera/sensor_model writer, made so
// that a DDS Security handshake that went nowhere does not leave the sensor unheard.
//
// Fast DDS 2.9 starts authenticating a remote participant once, on its first
// announcement; if that start fails on either side (the remote's identity not yet
// checkable, the handshake request never queued), nothing tries again for as long
// as both participants live, and the side that waits for the request (the larger
// GUID, which PKI-DH derives from the certificate's subject: a `sensor` identity
// waits for fusion) has no timer of its own. Lost handshake messages are resent;
// a handshake that never began is not. A new participant has a new GUID, which every
// remote authenticates afresh: so, under DDS Security, when no fusion reader matched
// within rehandshake_after_s, the writer and the participant are destroyed and made
// again, until wait_match_s is spent, and then the sensor publishes anyway as
// SensorModelPublisher does. Without security there is no handshake to lose: one
// participant waits the whole wait_match_s.
//
// Everything else the process makes on DDS (its source status writer, its ROS 2
// readers) goes on context(), after Create: on the participant that stays.
#include <cstdint>
#include <functional>
#include <memory>
#include <stop_token>

#include "core/Expected.h"
#include "dds/DdsContext.h"
#include "dds/SensorModelPublisher.h"

namespace tessera {

struct SensorConnectionOptions {
  SensorModelPublisherOptions publisher;  // its wait_match_s is the whole wait, over every participant
  // Under DDS Security: how long one participant waits for a fusion reader before
  // it is replaced (s, finite, > 0). Long enough for a handshake that did begin to
  // finish through a few lost messages (each is resent after 1 s).
  double rehandshake_after_s = 8.0;
  Status validate() const;
};

class SensorConnection {
 public:
  // Makes participant number `attempt` (1, 2, ...).
  using ContextFactory = std::function<Expected<std::unique_ptr<DdsContext>>(int attempt)>;

  // Each participant from DdsContext::Create(dds). Returns once a fusion reader
  // matched, wait_match_s passed or `stop` was requested (Create then prints no
  // start line). Fails on invalid options, or when a participant or the writer
  // cannot be made.
  static Expected<std::unique_ptr<SensorConnection>> Create(const DdsOptions& dds, const SensorConnectionOptions& options,
                                                            std::stop_token stop);
  // The same with each participant from make_context: the seam through which a test
  // gives the first participant an identity that cannot authenticate.
  static Expected<std::unique_ptr<SensorConnection>> Create(const ContextFactory& make_context,
                                                            const SensorConnectionOptions& options,
                                                            std::stop_token stop);

  DdsContext& context() { return *context_; }
  SensorModelPublisher& publisher() { return *publisher_; }
  // Participants destroyed and made again because none of theirs matched fusion.
  uint64_t participantRecreations() const { return recreations_; }

 private:
  SensorConnection() = default;
  // Destroyed in reverse: the publisher (which holds the writer) before the context
  // (which deletes the writer, then the participant).
  std::unique_ptr<DdsContext> context_;
  std::unique_ptr<SensorModelPublisher> publisher_;
  uint64_t recreations_ = 0;
};

}  // namespace tessera
