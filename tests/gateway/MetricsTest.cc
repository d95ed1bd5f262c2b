#include "gateway/Metrics.h"

#include <gtest/gtest.h>

#include <string>

namespace tessera {
namespace {

TEST(Metrics, HistogramBucketsAreCumulativeOnOutput) {
  LatencyHistogram h;
  h.observe(0.0001);  // first bucket
  h.observe(0.003);   // le 0.005
  h.observe(100.0);   // +Inf only
  const auto s = h.snapshot();
  EXPECT_EQ(s.count, 3u);
  EXPECT_NEAR(s.sum_s, 100.0031, 1e-6);
  PrometheusText t;
  t.family("x_seconds", "histogram", "help");
  t.histogram("x_seconds", s);
  const std::string& o = t.text();
  EXPECT_NE(o.find("# HELP x_seconds help\n# TYPE x_seconds histogram\n"), std::string::npos);
  EXPECT_NE(o.find("x_seconds_bucket{le=\"0.0005\"} 1\n"), std::string::npos) << o;
  EXPECT_NE(o.find("x_seconds_bucket{le=\"0.0025\"} 1\n"), std::string::npos) << o;
  EXPECT_NE(o.find("x_seconds_bucket{le=\"0.005\"} 2\n"), std::string::npos) << o;
  EXPECT_NE(o.find("x_seconds_bucket{le=\"2.5\"} 2\n"), std::string::npos) << o;
  EXPECT_NE(o.find("x_seconds_bucket{le=\"+Inf\"} 3\n"), std::string::npos) << o;
  EXPECT_NE(o.find("x_seconds_count 3\n"), std::string::npos) << o;
}

// A histogram counted elsewhere (fusion's): its cumulative counts as given, labels
// before le; counts that do not fit the bounds write nothing.
TEST(Metrics, AHistogramFromBoundsAndCumulativeCounts) {
  PrometheusText t;
  EXPECT_TRUE(t.histogram("y_seconds", {0.001, 0.01}, {1, 3, 4}, 0.0255, 4, {{"k", "v"}}));
  EXPECT_EQ(t.text(),
            "y_seconds_bucket{k=\"v\",le=\"0.001\"} 1\n"
            "y_seconds_bucket{k=\"v\",le=\"0.01\"} 3\n"
            "y_seconds_bucket{k=\"v\",le=\"+Inf\"} 4\n"
            "y_seconds_sum{k=\"v\"} 0.0255\n"
            "y_seconds_count{k=\"v\"} 4\n");
  PrometheusText bad;
  EXPECT_FALSE(bad.histogram("z_seconds", {0.001, 0.01}, {1, 3}, 0.0, 3));
  EXPECT_EQ(bad.text(), "");
}

TEST(Metrics, LabelValuesAreEscaped) {
  PrometheusText t;
  t.sample("m", 1.5, {{"a", "q\"b\\c\nd"}});
  EXPECT_EQ(t.text(), "m{a=\"q\\\"b\\\\c\\nd\"} 1.5\n");
}

}  // namespace
}  // namespace tessera
