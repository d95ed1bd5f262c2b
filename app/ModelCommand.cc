#include "app/ModelCommand.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "app/CliHelp.h"
#include "app/OptionChecks.h"
#include "components/TelemetricModel.h"

namespace tessera {

namespace {

struct ModelCliOptions {
  std::string elementary = "dirac";
  std::string reading_m;  // a range in metres, or "none"
  bool probabilities = false;
  TelemetricModelOptions model;
};

// %.17g round-trips a double; infinities spelled the same on every libc.
void PrintDouble(std::string& out, double v, const char* format) {
  if (std::isinf(v)) {
    out += v > 0 ? "inf" : "-inf";
    return;
  }
  char buf[40];
  std::snprintf(buf, sizeof buf, format, v);
  out += buf;
}

void RunModel(ModelCliOptions& o) {
  auto elementary = ParseElementaryModel(o.elementary);
  if (!elementary) throw CLI::ValidationError("--elementary", elementary.error().message);
  o.model.elementary = *elementary;
  auto model = TelemetricModel::Create(o.model);
  if (!model) throw CLI::ValidationError("tessera model", model.error().message);

  Reading z = Reading::NoImpact();
  if (o.reading_m != "none") {
    // Whole-string parse: "1.2m" or "" must be refused, not read as 1.2 or 0.
    char* end = nullptr;
    const double r = std::strtod(o.reading_m.c_str(), &end);
    if (o.reading_m.empty() || end != o.reading_m.c_str() + o.reading_m.size())
      throw CLI::ValidationError("--reading-m", "'" + o.reading_m + "' is neither a range in metres nor 'none'");
    auto reading = model->readingFromRange(r);
    if (!reading) throw CLI::ValidationError("--reading-m", reading.error().message);
    z = *reading;
  }

  const int n = model->cells();
  std::vector<double> log_odds, p_occ, p_emp;
  model->evaluate(z, log_odds);
  if (o.probabilities) model->evaluateProbabilities(z, p_occ, p_emp);
  std::string out;
  out.reserve(static_cast<size_t>(n) * (o.probabilities ? 80 : 40));
  for (int k = 1; k <= n; ++k) {
    const size_t i = static_cast<size_t>(k - 1);
    out += std::to_string(k);
    out += ',';
    // %.15g prints k * C as the user typed C (0.15, not 0.15000000000000002).
    PrintDouble(out, k * o.model.cell_m, "%.15g");
    out += ',';
    PrintDouble(out, log_odds[i], "%.17g");
    if (o.probabilities) {
      out += ',';
      PrintDouble(out, p_occ[i], "%.17g");
      out += ',';
      PrintDouble(out, p_emp[i], "%.17g");
    }
    out += '\n';
  }
  if (std::fwrite(out.data(), 1, out.size(), stdout) != out.size() || std::fflush(stdout) != 0) {
    std::fprintf(stderr, "tessera model: cannot write the output\n");
    throw CLI::RuntimeError(2);
  }
}

}  // namespace

void AddModelCommand(CLI::App& app) {
  auto o = std::make_shared<ModelCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "model",
      "Print the 1D telemetric sensor model (eq. 4 and 6 with the error model) of one reading as CSV, "
      "one line per cell, no header: cell,range_m,log_odds[,p_z_occ,p_z_emp]. Cell k covers radii "
      "]k-1, k] * cell-m; range_m is k * cell-m, the cell's FAR edge. log_odds = "
      "ln P'(z|occ)/P'(z|emp), printed with %.17g ('inf'/'-inf' when p-on = 1 rules a case out). "
      "p_z_occ/p_z_emp are the error-model probabilities P'.");
  AddChoiceOption(*cmd, "--elementary", o->elementary, {"dirac", "gaussian", "short-reflection"},
                  "Elementary sensor model: dirac, gaussian or short-reflection");
  // The ranges are TelemetricModelOptions::validate()'s; the sigma's upper bound is
  // far beyond any range sensor's.
  cmd->add_option("--sigma-m", o->model.sigma_m, "Standard deviation of a reading (m), Gaussian models")
      ->check(FiniteIn(0.0, 1000.0));
  cmd->add_option("--prior-empty", o->model.prior_empty, "u: prior probability that a cell is empty, in ]0, 1[")
      ->check(FiniteIn(0.0, 1.0, IntervalEnds::kOpen));
  cmd->add_option("--p-on", o->model.p_on, "Probability that a reading is correct (error model), in [0, 1]")
      ->check(FiniteIn(0.0, 1.0));
  cmd->add_option("--cell-m", o->model.cell_m, "Radial cell size (m)")->check(FiniteIn(0.001, 10.0));
  cmd->add_option("--cells", o->model.cells, "N: number of radial cells")->check(FiniteIn(1, 1000000));
  cmd->add_option("--reading-m", o->reading_m,
                  "The reading (m, or 'none'): a range in metres (cell ceil(r / cell-m); 0 is cell 1; beyond the last cell is "
                  "'no impact'), or 'none' for no impact")
      ->required();
  cmd->add_flag("--probabilities", o->probabilities, "Add the columns p_z_occ,p_z_emp (default: off)");
  cmd->callback([o] { RunModel(*o); });
}

}  // namespace tessera
