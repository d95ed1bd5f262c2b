#include "gateway/Metrics.h"

#include <cmath>
#include <cstdio>

namespace tessera {

void LatencyHistogram::observe(double seconds) {
  if (!(seconds >= 0)) seconds = 0;  // NaN or negative (clock trouble): the first bucket
  size_t i = 0;
  while (i < kBoundsS.size() && seconds > kBoundsS[i]) ++i;
  buckets_[i].fetch_add(1, std::memory_order_relaxed);
  sum_ns_.fetch_add(static_cast<uint64_t>(std::llround(std::min(seconds, 1e6) * 1e9)), std::memory_order_relaxed);
}

LatencyHistogram::Snapshot LatencyHistogram::snapshot() const {
  Snapshot s;
  for (size_t i = 0; i < buckets_.size(); ++i) {
    s.buckets[i] = buckets_[i].load(std::memory_order_relaxed);
    s.count += s.buckets[i];
  }
  s.sum_s = static_cast<double>(sum_ns_.load(std::memory_order_relaxed)) * 1e-9;
  return s;
}

namespace {
std::string Number(double v) {
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  if (std::isnan(v)) return "NaN";
  char buf[64];
  if (v == std::floor(v) && std::fabs(v) < 1e15) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
  } else {
    std::snprintf(buf, sizeof buf, "%.9g", v);
  }
  return buf;
}

std::string Escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '\\') o += "\\\\";
    else if (c == '"') o += "\\\"";
    else if (c == '\n') o += "\\n";
    else o += c;
  }
  return o;
}
}  // namespace

void PrometheusText::family(const std::string& name, const std::string& type, const std::string& help) {
  std::string h;
  for (char c : help) h += c == '\n' ? ' ' : c;
  out_ += "# HELP " + name + " " + h + "\n# TYPE " + name + " " + type + "\n";
}

void PrometheusText::sample(const std::string& name, double value, const PromLabels& labels) {
  out_ += name;
  if (!labels.empty()) {
    out_ += '{';
    for (size_t i = 0; i < labels.size(); ++i) {
      if (i > 0) out_ += ',';
      out_ += labels[i].first + "=\"" + Escape(labels[i].second) + "\"";
    }
    out_ += '}';
  }
  out_ += ' ' + Number(value) + '\n';
}

void PrometheusText::histogram(const std::string& name, const LatencyHistogram::Snapshot& s) {
  uint64_t cum = 0;
  for (size_t i = 0; i < LatencyHistogram::kBoundsS.size(); ++i) {
    cum += s.buckets[i];
    sample(name + "_bucket", static_cast<double>(cum), {{"le", Number(LatencyHistogram::kBoundsS[i])}});
  }
  cum += s.buckets.back();
  sample(name + "_bucket", static_cast<double>(cum), {{"le", "+Inf"}});
  sample(name + "_sum", s.sum_s);
  sample(name + "_count", static_cast<double>(s.count));
}

bool PrometheusText::histogram(const std::string& name, const std::vector<double>& bounds,
                               const std::vector<uint64_t>& cumulative, double sum, uint64_t count,
                               const PromLabels& labels) {
  if (cumulative.size() != bounds.size() + 1) return false;
  for (size_t i = 0; i < bounds.size(); ++i) {
    PromLabels l = labels;
    l.emplace_back("le", Number(bounds[i]));
    sample(name + "_bucket", static_cast<double>(cumulative[i]), l);
  }
  PromLabels l = labels;
  l.emplace_back("le", "+Inf");
  sample(name + "_bucket", static_cast<double>(cumulative.back()), l);
  sample(name + "_sum", sum, labels);
  sample(name + "_count", static_cast<double>(count), labels);
  return true;
}

}  // namespace tessera
