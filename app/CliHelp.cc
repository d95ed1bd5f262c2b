#include "app/CliHelp.h"

#include <cctype>

namespace tessera {

namespace {
bool SameIgnoringCase(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  return true;
}
}  // namespace

void ShowDefaults(CLI::App& app) { app.option_defaults()->always_capture_default(); }

std::string JoinChoices(const std::vector<std::string>& words) {
  std::string s;
  for (const std::string& w : words) s += (s.empty() ? "" : "|") + w;
  return s;
}

std::string ChoiceError(std::string& text, const std::vector<std::string>& words) {
  for (const std::string& w : words)
    if (SameIgnoringCase(text, w)) {
      text = w;
      return "";
    }
  return "'" + text + "' is not one of " + JoinChoices(words);
}

CLI::Option* AddChoiceOption(CLI::App& cmd, const std::string& name, std::string& value,
                             const std::vector<std::string>& words, const std::string& description) {
  CLI::Validator member([words](std::string& text) { return ChoiceError(text, words); }, "");
  return cmd.add_option(name, value, description)
      ->transform(member)
      ->type_name(JoinChoices(words))
      ->default_str(value);
}

}  // namespace tessera
