#include "fusion/StageTimes.h"

#include <algorithm>

namespace tessera {

std::string_view ToString(FusionStage stage) {
  switch (stage) {
    case FusionStage::kTake: return "take";
    case FusionStage::kQueue: return "queue";
    case FusionStage::kDecode: return "decode";
    case FusionStage::kWarp: return "warp";
    case FusionStage::kAdd: return "add";
    case FusionStage::kLaneWait: return "lane_wait";
    case FusionStage::kPublish: return "publish";
    case FusionStage::kStatus: return "status";
    case FusionStage::kWait: return "wait";
  }
  return "unknown";
}

void StageTimes::add(FusionStage stage, int64_t ns) { ns_[static_cast<size_t>(stage)] += std::max<int64_t>(ns, 0); }

int64_t StageTimes::totalNs() const {
  int64_t sum = 0;
  for (int64_t v : ns_) sum += v;
  return sum;
}

int64_t StageTimes::busyNs() const { return totalNs() - ns(FusionStage::kWait) - ns(FusionStage::kLaneWait); }

StageTimes& StageTimes::operator+=(const StageTimes& other) {
  for (size_t i = 0; i < ns_.size(); ++i) ns_[i] += other.ns_[i];
  return *this;
}

}  // namespace tessera
