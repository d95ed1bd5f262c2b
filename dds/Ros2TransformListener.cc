#include "dds/Ros2TransformListener.h"

#include <cstdio>

#include "Ros2OdometryPubSubTypes.h"
#include "Ros2TfPubSubTypes.h"
#include "core/LogEscape.h"
#include "dds/Ros2TfCodec.h"

namespace tessera {

Expected<std::unique_ptr<Ros2TransformListener>> Ros2TransformListener::Create(
    DdsContext& ctx, const Ros2TransformListenerOptions& o, TransformBuffer& buffer) {
  std::unique_ptr<Ros2TransformListener> l(new Ros2TransformListener(o, buffer));
  auto moving = o.topics == TransformTopics::kTf
                    ? ctx.createReaderOn(TopicKind::kRos2Tf, o.tf_topic,
                                         dds::TypeSupport(new tf2_msgs::msg::dds_::TFMessage_PubSubType()))
                    : ctx.createReaderOn(TopicKind::kRos2Odometry, o.odometry_topic,
                                         dds::TypeSupport(new nav_msgs::msg::dds_::Odometry_PubSubType()));
  if (!moving) return moving.error();
  l->tf_reader_ = *moving;
  auto fixed = ctx.createReaderOn(TopicKind::kRos2TfStatic, o.tf_static_topic,
                                  dds::TypeSupport(new tf2_msgs::msg::dds_::TFMessage_PubSubType()));
  if (!fixed) return fixed.error();
  l->static_reader_ = *fixed;
  return l;
}

void Ros2TransformListener::attach(dds::WaitSet& waitset) {
  for (dds::DataReader* r : {tf_reader_, static_reader_}) {
    r->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
    waitset.attach_condition(r->get_statuscondition());
  }
}

void Ros2TransformListener::report(const std::string& what) {
  // A publisher sending bad transforms at 100 Hz must not flood the log: at most one
  // line a second, with the running count.
  const auto now = std::chrono::steady_clock::now();
  if (now - last_report_ < std::chrono::seconds(1)) return;
  last_report_ = now;
  std::fprintf(stderr, "%s: transform refused (%llu so far): %s\n", o_.log_prefix.c_str(),
               static_cast<unsigned long long>(c_.transforms_refused + c_.messages_malformed),
               EscapeForLog(what).c_str());
}

void Ros2TransformListener::drain() {
  const auto took = [this](uint64_t n) {
    c_.transforms_taken += n;
    if (n > 0) newest_ = std::chrono::steady_clock::now();
  };
  dds::SampleInfo info;
  tf2_msgs::msg::dds_::TFMessage_ tf;
  const auto take_tf = [&](dds::DataReader* reader, LinkKind kind) {
    for (TakeResult t; (t = TakeNext(reader, tf, info)) != TakeResult::kNone;) {
      ++c_.messages;
      if (t == TakeResult::kMalformed) {
        ++c_.messages_malformed;
        report("TFMessage: payload could not be deserialized");
        continue;
      }
      const TfIngestResult r = IngestTfMessage(tf, kind, buffer_);
      took(r.taken);
      c_.transforms_refused += r.refused;
      if (r.refused > 0) report(r.first_error);
    }
  };
  take_tf(static_reader_, LinkKind::kStatic);
  if (o_.topics == TransformTopics::kTf) {
    take_tf(tf_reader_, LinkKind::kDynamic);
    return;
  }
  nav_msgs::msg::dds_::Odometry_ odom;
  for (TakeResult t; (t = TakeNext(tf_reader_, odom, info)) != TakeResult::kNone;) {
    ++c_.messages;
    if (t == TakeResult::kMalformed) {
      ++c_.messages_malformed;
      report("Odometry: payload could not be deserialized");
      continue;
    }
    auto st = TransformFromRos2Odometry(odom);
    Status s = st ? buffer_.insert(*st, LinkKind::kDynamic) : Status(st.error());
    if (s) {
      took(1);
    } else {
      ++c_.transforms_refused;
      report(s.error().ToString());
    }
  }
}

}  // namespace tessera
