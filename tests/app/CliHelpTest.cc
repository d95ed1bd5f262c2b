// Every option of every `tessera` command explains itself in --help, by app/CliHelp.h's
// rule: its default (or REQUIRED, or a "(default: ...)" of its own; a flag's
// "(default: off)"), the unit a unit-bearing name promises, and a choice's words.
// The app walked is the one main() parses (app/TesseraApp.h), so a new option is
// held to the rule too. Then: a wrong choice is refused naming the choices,
// --version names the version and the commit, and a refused option stops a command
// before its slow start-up work.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "app/ShutdownSignal.h"
#include "app/TesseraApp.h"
#include "integration/TesseraProcess.h"
#include "support/TestIds.h"

namespace tessera {
namespace {

struct WalkedOption {
  std::string command;  // "fusion", "bench warp", ...
  const CLI::Option* option;
};

void Walk(const CLI::App& app, const std::string& command, std::vector<WalkedOption>& out) {
  for (const CLI::Option* o : app.get_options()) out.push_back({command, o});
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    Walk(*sub, command.empty() ? sub->get_name() : command + " " + sub->get_name(), out);
}

// The real command line, its commands' callbacks removed: a parse here runs nothing.
class TesseraCli : public ::testing::Test {
 protected:
  void SetUp() override {
    AddTesseraCommands(app_, shutdown_);
    Walk(app_, "", options_);
    Disarm(app_);
  }
  // The commands' callbacks hold the options their option values are parsed into: a
  // callback is replaced by a no-op but kept, or a parse would write into freed memory.
  struct CallbackAccess : CLI::App {
    static std::function<void()> CLI::App::*Final() { return &CallbackAccess::final_callback_; }
    static std::function<void()> CLI::App::*Complete() { return &CallbackAccess::parse_complete_callback_; }
  };
  static void Disarm(CLI::App& app, std::vector<std::function<void()>>& kept) {
    for (auto member : {CallbackAccess::Final(), CallbackAccess::Complete()})
      if (app.*member) kept.push_back(std::exchange(app.*member, [] {}));
    for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) Disarm(*sub, kept);
  }
  static void Disarm(CLI::App& app) { Disarm(app, KeptCallbacks()); }
  static std::vector<std::function<void()>>& KeptCallbacks() {
    static std::vector<std::function<void()>> kept;  // for the test program's life
    return kept;
  }
  // "OPTIONS" as --help shows them after the option's name ("FLOAT:in [0, 1]=0.5").
  std::string Shown(const CLI::Option* o) const {
    auto f = std::dynamic_pointer_cast<CLI::Formatter>(app_.get_formatter());
    return f ? f->make_option_opts(o) : std::string();
  }
  static std::string Name(const WalkedOption& w) { return "tessera " + w.command + " " + w.option->get_name(); }
  static bool IsBuiltIn(const CLI::Option* o) {
    return o->get_name() == "--help" || o->get_name() == "-h,--help" || o->get_name() == "--version";
  }
  // The error a parse of `line` throws ("" when it parses).
  std::string ParseError(const std::string& line) {
    try {
      app_.parse(line, false);
    } catch (const CLI::ParseError& e) {
      return e.what();
    }
    return "";
  }

  ShutdownSignal shutdown_;
  CLI::App app_{"tessera under test"};
  std::vector<WalkedOption> options_;
};

TEST_F(TesseraCli, WalksEveryCommand) {
  std::set<std::string> commands;
  for (const WalkedOption& w : options_) commands.insert(w.command);
  for (const char* c : {"demo", "laser", "fusion", "gateway", "model", "depth", "bench warp", "bench wavelet",
                        "bench wire", "bench fusion", "bench tf", "bench octree"})
    EXPECT_TRUE(commands.count(c)) << c;
}

TEST_F(TesseraCli, EveryOptionShowsItsDefault) {
  std::string missing;
  for (const WalkedOption& w : options_) {
    const CLI::Option* o = w.option;
    if (IsBuiltIn(o)) continue;
    const std::string desc = o->get_description();
    const bool says_default = desc.find("(default: ") != std::string::npos;
    bool ok;
    if (o->get_type_size() == 0) {
      ok = desc.find("(default: off)") != std::string::npos;
    } else {
      const std::string shown = Shown(o);
      const bool shows_value = !o->get_default_str().empty() && shown.find("=" + o->get_default_str()) != std::string::npos;
      ok = o->get_required() || shows_value || says_default;
    }
    if (!ok) missing += "\n  " + Name(w) + " " + Shown(o) + "  " + desc;
  }
  EXPECT_TRUE(missing.empty()) << "options whose --help shows no default:" << missing;
}

TEST_F(TesseraCli, EveryValueWithAUnitNamesIt) {
  // The name's suffix and the spellings of its unit in the description.
  const std::vector<std::pair<std::string, std::string>> units = {
      {"-m", "m"},   {"-hz", "Hz"}, {"-s", "s"},         {"-ns", "ns"}, {"-ms", "ms"},
      {"-mb", "MB|MiB"}, {"-deg", "degrees|deg"}, {"-px", "px"}};
  std::string missing;
  int with_unit = 0;
  for (const WalkedOption& w : options_) {
    const std::string name = w.option->get_name();
    for (const auto& [suffix, unit] : units) {
      if (name.size() <= suffix.size() || name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
        continue;
      ++with_unit;
      const std::regex names_unit("\\((" + unit + ")[);, ]");
      if (!std::regex_search(w.option->get_description(), names_unit))
        missing += "\n  " + Name(w) + " (" + unit + "): " + w.option->get_description();
    }
  }
  EXPECT_GT(with_unit, 20);
  EXPECT_TRUE(missing.empty()) << "options whose name has a unit that their --help does not name:" << missing;
}

TEST_F(TesseraCli, ChoicesShowTheirWords) {
  std::string dumps;
  for (const WalkedOption& w : options_) {
    const std::string shown = Shown(w.option);
    if (shown.find("ENUM") != std::string::npos || shown.find("->") != std::string::npos ||
        shown.find('{') != std::string::npos)
      dumps += "\n  " + Name(w) + " " + shown;
  }
  EXPECT_TRUE(dumps.empty()) << "choices shown as CLI11's mapping, not as words:" << dumps;
  std::map<std::string, std::string> expected = {{"fusion --overflow", "auto|newest-wins|back-pressure"},
                                                 {"laser --pose-source", "tf|odom|fixed"},
                                                 {"fusion --backend", "exact|sampling|line|cpu|gl"},
                                                 {"fusion --cpu-simd", "best|sse2|avx2|avx512"},
                                                 {"fusion --gl-filter", "box|texture"},
                                                 {"laser --transport", "udp|shm"}};
  for (const WalkedOption& w : options_) {
    auto it = expected.find(w.command + " " + w.option->get_name());
    if (it == expected.end()) continue;
    EXPECT_EQ(Shown(w.option).rfind(" " + it->second, 0), 0u) << Name(w) << ":" << Shown(w.option);
    expected.erase(it);
  }
  EXPECT_TRUE(expected.empty()) << expected.size() << " choice options not found";
}

TEST_F(TesseraCli, AWrongChoiceIsRefusedNamingTheChoices) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"fusion --overflow sideways", "auto|newest-wins|back-pressure"},
      {"fusion --backend cuda", "exact|sampling|line|cpu|gl"},
      {"fusion --cpu-simd neon", "best|sse2|avx2|avx512"},
      {"fusion --gl-filter mipmap", "box|texture"},
      {"laser --sensor-id x --pose-source gps", "tf|odom|fixed"},
      {"gateway --transport tcp", "udp|shm"},
      {"depth --sensor-id x --model perfect", "ideal|gaussian|half-gaussian"},
      {"bench wavelet --log x --json y --method slow", "lazy|exhaustive|patch|fuse|live"},
      {"bench wavelet --log x --json y --model exact", "dirac|paper"},
      // The enum's numbers, which CLI11's CheckedTransformer also took, are no choice.
      {"fusion --overflow 1", "auto|newest-wins|back-pressure"},
  };
  for (const auto& [line, words] : cases) {
    SCOPED_TRACE(line);
    CLI::App app{"tessera under test"};
    AddTesseraCommands(app, shutdown_);
    Disarm(app);
    std::string error;
    try {
      app.parse(line, false);
    } catch (const CLI::ParseError& e) {
      error = e.what();
    }
    EXPECT_NE(error.find("is not one of " + words), std::string::npos) << error;
  }
}

TEST_F(TesseraCli, AChoiceIgnoresCase) {
  EXPECT_EQ(ParseError("fusion --overflow Newest-Wins --transport UDP"), "");
}

TEST_F(TesseraCli, VersionNamesTheVersionAndTheCommit) {
  std::string text;
  try {
    app_.parse("--version", false);
  } catch (const CLI::ParseError& e) {
    text = e.what();
  }
  EXPECT_TRUE(std::regex_search(text, std::regex(R"(^tessera \d+\.\d+\.\d+ \(commit ([0-9a-f]{7,40}|unknown)\)$)")))
      << text;
}

// Through the binary: an option refused is refused before the command's slow start-up
// (fusion's heap prefault, DDS participants), with the message and an exit status of
// its own.
class StartUp : public ::testing::Test {
 protected:
  void SetUp() override {
    static const int domain_id = ClaimTestDomain();
    domain_ = std::to_string(domain_id);
    dir_ = fs::temp_directory_path() / ("tessera-cli-help-" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (HasFailure())
      PrintLogTails(dir_);
    else
      fs::remove_all(dir_);
  }
  fs::path dir_;
  std::string domain_;
};

TEST_F(StartUp, FusionRefusesAWindowTooLargeForTheCellBeforeItsHeapPrefault) {
  // 655 m of 1 mm cells: each option in its range, the two together beyond the window's
  // 65536 cells (FusionServiceOptions::validate()).
  TesseraProcess p("fusion", {"fusion", "--domain", domain_, "--cell-m", "0.001", "--window-m", "655"}, dir_);
  const int status = p.waitExit(15.0);
  EXPECT_GT(status, 0);
  EXPECT_LT(status, 128);
  EXPECT_NE(p.err().find("window"), std::string::npos) << p.err();
  EXPECT_EQ(p.err().find("heap prefault"), std::string::npos) << "refused after its start-up work:\n" << p.err();
}

TEST_F(StartUp, GatewayRefusesANonLoopbackBindWithoutATokenBeforeLoadingAndJoining) {
  // Without a token: refused in the command's words, before the map file is read (it
  // does not exist: reading it would say so) and before DDS.
  ::unsetenv("TESSERA_GATEWAY_TOKEN");
  TesseraProcess p("gateway", {"gateway", "--domain", domain_, "--port", "0", "--bind", "0.0.0.0", "--map-file",
                               (dir_ / "absent" / "map.twmf").string()}, dir_);
  const int status = p.waitExit(15.0);
  EXPECT_GT(status, 0);
  EXPECT_LT(status, 128);
  EXPECT_NE(p.err().find("--token-file"), std::string::npos) << p.err();
  EXPECT_EQ(p.err().find("map.twmf"), std::string::npos) << "refused after loading the map:\n" << p.err();
  EXPECT_EQ(p.out().find("http://"), std::string::npos) << p.out();
}

// A benchmark that cannot run says why (CLI11 prints a ValidationError, not a
// RuntimeError: the command must), with an exit status of its own.
TEST_F(StartUp, AFailedBenchmarkSaysWhy) {
  TesseraProcess octree("bench-octree", {"bench", "octree", "--tum", (dir_ / "absent").string(), "--json",
                                         (dir_ / "octree.json").string()}, dir_);
  EXPECT_EQ(octree.waitExit(30.0), 2) << octree.err();
  EXPECT_NE(octree.err().find("absent"), std::string::npos) << "no reason given:\n" << octree.err();
  // A JSON file it cannot write, after a run that worked.
  const std::string log = std::string(TESSERA_DATA_DIR) + "/intel-lab/intel-corrected.log.gz";
  if (!fs::exists(log)) GTEST_SKIP() << "needs " << log;
  TesseraProcess wavelet("bench-wavelet", {"bench", "wavelet", "--log", log, "--cell-m", "0.5", "--json",
                                           (dir_ / "absent" / "wavelet.json").string()}, dir_);
  EXPECT_EQ(wavelet.waitExit(120.0), 2) << wavelet.err();
  EXPECT_NE(wavelet.err().find("wavelet.json"), std::string::npos) << "no reason given:\n" << wavelet.err();
}

// `tessera bench warp`'s errors are differences of log-odds: its table and its JSON say so.
TEST_F(StartUp, BenchWarpSaysItsErrorsAreLogOdds) {
  const std::string log = std::string(TESSERA_DATA_DIR) + "/fr079/freiburg-079-corrected.log.gz";
  if (!fs::exists(log)) GTEST_SKIP() << "needs " << log;
  const fs::path json = dir_ / "warp.json";
  TesseraProcess p("bench-warp",
                   {"bench", "warp", "--log", log, "--backend", "exact", "--scans", "2", "--json", json.string()}, dir_);
  ASSERT_EQ(p.waitExit(60.0), 0) << p.err();
  EXPECT_NE(p.out().find("mean_abs_err (log-odds)"), std::string::npos) << p.out();
  EXPECT_NE(p.out().find("max_abs_err (log-odds)"), std::string::npos) << p.out();
  std::ifstream in(json);
  const nlohmann::json report = nlohmann::json::parse(in, nullptr, false);
  ASSERT_TRUE(report.is_object());
  EXPECT_EQ(report.value("error_unit", ""), "log-odds");
  ASSERT_FALSE(report["results"].empty());
  EXPECT_TRUE(report["results"][0].contains("mean_abs_err"));  // the field names stay
}

}  // namespace
}  // namespace tessera
