// Every numeric option of every `tessera` command refuses NaN, the infinities and
// values far outside its range: the process exits with a status of its own (not a
// signal: no abort, no core dump), quickly (before it starts DDS or HTTP), and says
// on stderr which option it refused. The table lists every numeric option; a test
// reads each command's --help and fails on a numeric option the table lacks, so that
// a new option is swept too.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cctype>
#include <fstream>
#include <map>
#include <ostream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "integration/TesseraProcess.h"
#include "support/TestIds.h"

namespace tessera {
namespace {

// A command, the arguments that make the rest of its command line complete, and one
// of its numeric options. "{dir}" and "{file}" become the test's folder and an empty
// file in it (options that check that a path exists).
struct NumericOption {
  std::string command;  // "gateway", "bench warp", ...
  std::string option;   // "--cell-m"
};

const std::vector<std::string>& BaseArgs(const std::string& command) {
  static const std::map<std::string, std::vector<std::string>> args = {
      {"gateway", {"gateway", "--port", "0"}},
      {"fusion", {"fusion"}},
      {"laser", {"laser", "--sensor-id", "refusal"}},
      {"depth", {"depth", "--path", "{dir}", "--sensor-id", "refusal"}},
      {"demo", {"demo"}},
      {"model", {"model", "--reading-m", "1"}},
      {"bench warp", {"bench", "warp", "--log", "{file}", "--backend", "exact", "--json", "{dir}/out.json"}},
      {"bench wavelet", {"bench", "wavelet", "--log", "{file}", "--json", "{dir}/out.json"}},
      {"bench wire", {"bench", "wire", "--log", "{file}"}},
      {"bench fusion", {"bench", "fusion"}},
      {"bench tf", {"bench", "tf"}},
      {"bench octree", {"bench", "octree", "--tum", "{dir}", "--json", "{dir}/out.json"}},
  };
  return args.at(command);
}

// Every numeric option of every command (`tessera COMMAND --help`: FLOAT and INT).
const std::vector<NumericOption> kNumericOptions = {
    // DDS options, shared by gateway, fusion, laser and depth.
    {"gateway", "--domain"}, {"fusion", "--domain"}, {"laser", "--domain"}, {"depth", "--domain"},
    {"gateway", "--port"}, {"gateway", "--cell-m"}, {"gateway", "--clamp"}, {"gateway", "--save-period-s"},
    {"gateway", "--max-map-file-mb"},
    {"fusion", "--cell-m"}, {"fusion", "--clamp"}, {"fusion", "--safety-radius-m"}, {"fusion", "--lanes"},
    {"fusion", "--publish-hz"}, {"fusion", "--map-hz"}, {"fusion", "--status-hz"}, {"fusion", "--queue"},
    {"fusion", "--queue-newest-wins"}, {"fusion", "--stale-after-s"}, {"fusion", "--window-m"},
    {"fusion", "--window-height-m"}, {"fusion", "--window-step-cells"}, {"fusion", "--evict-radius-m"},
    {"fusion", "--evict-idle-s"},
    {"fusion", "--prefault-mb"}, {"fusion", "--max-batch"},
    {"laser", "--pose"}, {"laser", "--mount"}, {"laser", "--corner"}, {"laser", "--epoch-ns"}, {"laser", "--rate-hz"},
    {"laser", "--replay-max-hz"}, {"laser", "--max-scans"}, {"laser", "--skip-scans"},
    {"laser", "--no-return-at-or-above-m"}, {"laser", "--wait-match-s"}, {"laser", "--wait-match-count"}, {"laser", "--rehandshake-after-s"},
    {"laser", "--prior-empty"},
    {"laser", "--p-on"}, {"laser", "--range-cell-m"}, {"laser", "--sigma-m"}, {"laser", "--tf-wait-s"},
    {"laser", "--tf-history-s"}, {"laser", "--max-tilt-deg"},
    {"depth", "--rate-hz"}, {"depth", "--max-frames"}, {"depth", "--wait-match-s"}, {"depth", "--wait-match-count"}, {"depth", "--rehandshake-after-s"},
    {"depth", "--band-rows"},
    {"depth", "--null-band-px"}, {"depth", "--min-range-m"}, {"depth", "--max-range-m"}, {"depth", "--p-occ"},
    {"depth", "--p-free"}, {"depth", "--prior"}, {"depth", "--range-cell-m"}, {"depth", "--grid-cell-m"},
    {"depth", "--tf-wait-s"}, {"depth", "--tf-history-s"}, {"depth", "--max-tilt-deg"}, {"depth", "--pose"},
    {"depth", "--mount"},
    {"demo", "--port"}, {"demo", "--duration"}, {"demo", "--domain"}, {"demo", "--rate-hz"}, {"demo", "--replay-max-hz"},
    {"demo", "--no-return-at-or-above-m"}, {"demo", "--shards"},
    {"model", "--sigma-m"}, {"model", "--prior-empty"}, {"model", "--p-on"}, {"model", "--cell-m"}, {"model", "--cells"},
    {"bench warp", "--scans"}, {"bench warp", "--cell-m"}, {"bench warp", "--batch"},
    {"bench wavelet", "--cell-m"}, {"bench wavelet", "--compress"}, {"bench wavelet", "--replay-hz"},
    {"bench wire", "--scans"}, {"bench wire", "--cell-m"},
    {"bench fusion", "--sensors"}, {"bench fusion", "--rate"}, {"bench fusion", "--duration"},
    {"bench fusion", "--prefault-mb"}, {"bench fusion", "--lanes"}, {"bench fusion", "--domain"},
    {"bench fusion", "--vehicles"}, {"bench fusion", "--shards"}, {"bench fusion", "--max-batch"},
    {"bench tf", "--lookups"},
    {"bench octree", "--cell-m"}, {"bench octree", "--max-frames"}, {"bench octree", "--dense-frames"},
    {"bench octree", "--pixel-stride"}, {"bench octree", "--max-range-m"}, {"bench octree", "--p-occ"},
    {"bench octree", "--p-free"}, {"bench octree", "--max-free-block-level"}, {"bench octree", "--threads"},
};

void PrintTo(const NumericOption& o, std::ostream* os) { *os << "tessera " << o.command << " " << o.option; }

// Options that take several numbers (x_m y_m yaw_rad): the bad value is one of them.
int ValueCount(const NumericOption& o) { return o.option == "--pose" || o.option == "--mount" ? 3 : 1; }

// Values no numeric option documents: every option must refuse each of them.
const std::vector<std::string> kBadValues = {"nan", "inf", "-inf", "1e300", "-1e300"};

std::string Substitute(std::string a, const fs::path& dir) {
  for (const auto& [key, value] : {std::pair<std::string, std::string>{"{dir}", dir.string()},
                                   std::pair<std::string, std::string>{"{file}", (dir / "empty.log").string()}})
    for (size_t at = a.find(key); at != std::string::npos; at = a.find(key))
      a.replace(at, key.size(), value);
  return a;
}

// A folder per test (the processes' logs, kept with their ends printed when a test
// fails) and one DDS domain per test process, for a command that starts when it
// should not have: a whole run of this binary holds more tests than there are domains.
class OptionRefusal : public ::testing::Test {
 protected:
  void SetUp() override {
    static const int domain_id = ClaimTestDomain();
    domain_ = std::to_string(domain_id);
    dir_ = fs::temp_directory_path() / ("tessera-option-refusal-" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    std::ofstream(dir_ / "empty.log").flush();
  }
  void TearDown() override {
    if (HasFailure()) {
      std::printf("logs kept in %s\n", dir_.c_str());
      PrintLogTails(dir_);
    } else {
      fs::remove_all(dir_);
    }
  }

  fs::path dir_;
  std::string domain_;

  // Runs `tessera COMMAND ... OPTION=VALUE` (the = form, so that "-inf" is a value)
  // and checks the refusal.
  void ExpectRefused(const std::string& command, const std::string& option, const std::vector<std::string>& values,
                     const std::string& name) {
    std::vector<std::string> args;
    for (const std::string& a : BaseArgs(command)) args.push_back(Substitute(a, dir_));
    // A process that would start anyway stays off every other test's DDS domain.
    const bool takes_domain = option != "--domain" && (command == "gateway" || command == "fusion" ||
                                                       command == "laser" || command == "depth" || command == "demo");
    if (takes_domain) args.insert(args.end(), {"--domain", domain_});
    if (values.size() == 1) {
      args.push_back(option + "=" + values[0]);
    } else {
      args.push_back(option);
      args.insert(args.end(), values.begin(), values.end());
    }
    TesseraProcess p(name, args, dir_);
    const int status = p.waitExit(15.0);
    std::string line;
    for (const std::string& a : args) line += " " + a;
    EXPECT_NE(status, -1) << "still running after 15 s:" << line;
    EXPECT_NE(status, 0) << "accepted:" << line;
    EXPECT_LT(status, 128) << "killed by signal " << status - 128 << ":" << line << "\n" << p.err();
    EXPECT_NE(p.err().find(option), std::string::npos) << "stderr does not name " << option << ":" << line << "\n"
                                                        << p.err();
  }
};

class EveryNumericOption : public OptionRefusal,
                           public ::testing::WithParamInterface<std::tuple<NumericOption, std::string>> {};

TEST_P(EveryNumericOption, RefusesNonFiniteAndFarOutOfRangeValues) {
  const auto& [o, value] = GetParam();
  std::vector<std::string> values(ValueCount(o), "0");
  values[0] = value;
  // An option of three numbers takes them as separate arguments, where CLI11 reads
  // "-inf" as an option name: that one would be refused for the wrong reason.
  if (values.size() > 1 && value == "-inf") GTEST_SKIP() << o.option << " takes its numbers as separate arguments";
  ExpectRefused(o.command, o.option, values, "refused");
}

std::string ParamName(const ::testing::TestParamInfo<std::tuple<NumericOption, std::string>>& info) {
  const auto& [o, value] = info.param;
  std::string name = o.command + "_" + o.option.substr(2) + "_" + value;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return name;
}

INSTANTIATE_TEST_SUITE_P(AllCommands, EveryNumericOption,
                         ::testing::Combine(::testing::ValuesIn(kNumericOptions), ::testing::ValuesIn(kBadValues)),
                         ParamName);

// Values inside what the CLI parses but outside what the command can use: they used
// to reach a TESSERA_CHECK (an abort) or turn a limit off.
struct OutOfRange {
  std::string command, option, value;
};

void PrintTo(const OutOfRange& c, std::ostream* os) {
  *os << "tessera " << c.command << " " << c.option << "=" << c.value;
}

class OutOfRangeValue : public OptionRefusal, public ::testing::WithParamInterface<OutOfRange> {};

TEST_P(OutOfRangeValue, IsRefusedNamingTheOption) {
  const OutOfRange& c = GetParam();
  ExpectRefused(c.command, c.option, {c.value}, "refused");
}

INSTANTIATE_TEST_SUITE_P(
    AllCommands, OutOfRangeValue,
    ::testing::Values(OutOfRange{"gateway", "--cell-m", "1e-9"}, OutOfRange{"gateway", "--cell-m", "1e6"},
                      OutOfRange{"gateway", "--cell-m", "0"}, OutOfRange{"gateway", "--cell-m", "-0.05"},
                      OutOfRange{"gateway", "--max-map-file-mb", "0.5"}, OutOfRange{"fusion", "--cell-m", "1e-9"},
                      OutOfRange{"fusion", "--cell-m", "100"}, OutOfRange{"fusion", "--clamp", "0"},
                      OutOfRange{"fusion", "--queue", "0"}, OutOfRange{"fusion", "--queue-newest-wins", "0"},
                      OutOfRange{"fusion", "--stale-after-s", "0"}, OutOfRange{"fusion", "--window-m", "0"},
                      OutOfRange{"fusion", "--window-step-cells", "0"},
                      OutOfRange{"fusion", "--safety-radius-m", "-1"}, OutOfRange{"fusion", "--shard", "2/2"},
                      OutOfRange{"fusion", "--shard", "0/257"}, OutOfRange{"fusion", "--shard", "1"},
                      // The texture filter is the gl backend's; the default backend is cpu.
                      OutOfRange{"fusion", "--gl-filter", "texture"}, OutOfRange{"bench fusion", "--gl-filter", "texture"},
                      OutOfRange{"fusion", "--gl-grid", "host"}, OutOfRange{"fusion", "--max-batch", "65"}, OutOfRange{"fusion", "--gl-batch-kernel", "compute"}, OutOfRange{"bench fusion", "--gl-grid", "gpu"},
                      OutOfRange{"laser", "--p-on", "2"},
                      OutOfRange{"laser", "--prior-empty", "1"}, OutOfRange{"laser", "--range-cell-m", "0"},
                      OutOfRange{"laser", "--sigma-m", "-1"}, OutOfRange{"laser", "--wait-match-s", "-1"}, OutOfRange{"laser", "--wait-match-count", "0"},
                      OutOfRange{"laser", "--rehandshake-after-s", "0"},
                      OutOfRange{"laser", "--max-scans", "-1"}, OutOfRange{"laser", "--skip-scans", "-1"},
                      OutOfRange{"depth", "--p-occ", "1"}, OutOfRange{"depth", "--range-cell-m", "0"},
                      OutOfRange{"depth", "--min-range-m", "-1"}, OutOfRange{"depth", "--null-band-px", "-1"},
                      OutOfRange{"depth", "--wait-match-s", "-1"},
                      OutOfRange{"depth", "--rehandshake-after-s", "0"}, OutOfRange{"model", "--cells", "0"},
                      OutOfRange{"model", "--cell-m", "0"}, OutOfRange{"bench warp", "--cell-m", "0"},
                      OutOfRange{"bench warp", "--scans", "0"}, OutOfRange{"bench warp", "--batch", "-1"}, OutOfRange{"bench wavelet", "--cell-m", "0"},
                      OutOfRange{"bench wavelet", "--replay-hz", "-1"},
                      OutOfRange{"bench wire", "--cell-m", "0"},
                      OutOfRange{"bench octree", "--pixel-stride", "0"}, OutOfRange{"bench octree", "--p-free", "1"}),
    [](const ::testing::TestParamInfo<OutOfRange>& info) {
      std::string name = info.param.command + "_" + info.param.option.substr(2) + "_" + info.param.value;
      for (char& c : name)
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
      return name + "_" + std::to_string(info.index);
    });

// A sensor id is written into log lines on every host: one with a newline or an
// escape sequence is refused where it is given.
TEST_F(OptionRefusal, ASensorIdWithAControlCharacterIsRefused) {
  for (const char* command : {"laser", "depth"})
    for (const std::string id : {"a\nb", "red\x1b[31m", "tab\there"}) {
      std::vector<std::string> args;
      for (const std::string& a : BaseArgs(command))
        if (a != "--sensor-id" && a != "refusal") args.push_back(Substitute(a, dir_));
      args.insert(args.end(), {"--domain", domain_, "--sensor-id", id});
      TesseraProcess p("sensor-id", args, dir_);
      const int status = p.waitExit(15.0);
      EXPECT_GT(status, 0) << command;
      EXPECT_LT(status, 128) << command;
      EXPECT_NE(p.err().find("--sensor-id must not contain control characters"), std::string::npos)
          << command << ": " << p.err();
    }
}

// An id that is not UTF-8 (fusion would refuse every model of it) is refused up front.
TEST_F(OptionRefusal, ASensorIdThatIsNotUtf8IsRefused) {
  for (const char* command : {"laser", "depth"}) {
    std::vector<std::string> args;
    for (const std::string& a : BaseArgs(command))
      if (a != "--sensor-id" && a != "refusal") args.push_back(Substitute(a, dir_));
    args.insert(args.end(), {"--domain", domain_, "--sensor-id", "lms\xff"});
    TesseraProcess p("sensor-id", args, dir_);
    const int status = p.waitExit(15.0);
    EXPECT_GT(status, 0) << command;
    EXPECT_LT(status, 128) << command;
    EXPECT_NE(p.err().find("--sensor-id must be UTF-8 text"), std::string::npos) << command << ": " << p.err();
  }
}

// --vehicle names ROS 2 topics (rt/NAME/map): anything but a name token is refused
// before DDS, naming the option.
TEST_F(OptionRefusal, AVehicleThatIsNotARos2NameTokenIsRefused) {
  const std::string too_long(64, 'v');
  for (const char* command : {"laser", "depth"})
    for (const std::string& name : std::vector<std::string>{"", "9lives", "a-b", "a/b", "_a", "caf\xc3\xa9", too_long}) {
      std::vector<std::string> args;
      for (const std::string& a : BaseArgs(command)) args.push_back(Substitute(a, dir_));
      args.insert(args.end(), {"--domain", domain_, "--vehicle", name});
      TesseraProcess p("vehicle", args, dir_);
      const int status = p.waitExit(15.0);
      EXPECT_GT(status, 0) << command << " --vehicle '" << name << "'";
      EXPECT_LT(status, 128) << command;
      EXPECT_NE(p.err().find("--vehicle"), std::string::npos) << command << ": " << p.err();
      EXPECT_NE(p.err().find("ROS 2 name token"), std::string::npos) << command << ": " << p.err();
    }
}

// The table above lists every numeric option that each command's --help shows
// (FLOAT or INT, alone, as a list or "x 3"), so that a new option is swept too.
TEST_F(OptionRefusal, TheTableListsEveryNumericOptionOfEveryCommand) {
  std::set<std::pair<std::string, std::string>> listed;
  for (const NumericOption& o : kNumericOptions) listed.insert({o.command, o.option});
  const std::regex numeric(R"(^\s+(?:-\w,)?(--[\w-]+) (FLOAT|INT)\b)");
  for (const std::string command :
       {"gateway", "fusion", "laser", "depth", "demo", "model", "bench warp", "bench wavelet", "bench wire",
        "bench fusion", "bench tf", "bench octree"}) {
    std::vector<std::string> args;
    std::istringstream words(command);
    for (std::string w; words >> w;) args.push_back(w);
    args.push_back("--help");
    TesseraProcess help("help", args, dir_);
    ASSERT_EQ(help.waitExit(10.0), 0) << command;
    std::istringstream lines(help.out());
    int found = 0;
    for (std::string line; std::getline(lines, line);) {
      std::smatch m;
      if (!std::regex_search(line, m, numeric)) continue;
      ++found;
      EXPECT_TRUE(listed.count({command, m[1].str()})) << "tessera " << command << " " << m[1].str()
                                                       << " is numeric and not in kNumericOptions";
    }
    EXPECT_GT(found, 0) << command;
  }
}

}  // namespace
}  // namespace tessera
