#pragma once
// How every option of `tessera` explains itself in --help, one rule for all commands
// (tests/app/CliHelpTest.cc holds every option to it):
//  - an option that takes a value shows its default as CLI11 does ("=0.05"), or is
//    REQUIRED, or, where no value stands for "not given", its description says what
//    then happens in a "(default: ...)" of its own, e.g. "(default: none)";
//  - a flag's description says "(default: off)";
//  - a value with a unit (a name ending -m, -hz, -s, -ns, -mb, -deg, -px) names it in
//    its description, in a parenthesis that starts with it: "(m)", "(Hz; 0: off)";
//  - a choice shows its words, "fast|recorded", not the enum values they map to, and
//    a wrong word is refused naming them.
#include <CLI/CLI.hpp>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace tessera {

// Every option added to `app` from now on, and to the subcommands added to it from
// now on, shows its value at that moment as its default.
void ShowDefaults(CLI::App& app);

// "'x' is not one of a|b|c" when `text` is none of `words` (matched ignoring case,
// and then spelled as the word), else "".
std::string ChoiceError(std::string& text, const std::vector<std::string>& words);

// "a|b|c".
std::string JoinChoices(const std::vector<std::string>& words);

// An option whose value is one of `words`.
CLI::Option* AddChoiceOption(CLI::App& cmd, const std::string& name, std::string& value,
                             const std::vector<std::string>& words, const std::string& description);

// Words and the enum values they stand for, in the order --help lists them.
template <typename Enum>
using Choices = std::vector<std::pair<std::string, Enum>>;

// An option whose words stand for the values of an enum (or of an std::optional of
// one: unset shows no default, so `description` must say it).
template <typename T, typename Enum>
CLI::Option* AddChoiceOption(CLI::App& cmd, const std::string& name, T& value,
                             const Choices<Enum>& choices,
                             const std::string& description) {
  static_assert(std::is_enum_v<Enum>);
  std::vector<std::string> words;
  for (const auto& c : choices) words.push_back(c.first);
  // CLI11 converts the enum's number, the word's stand-in after this transform.
  CLI::Validator to_number(
      [choices, words](std::string& text) {
        std::string e = ChoiceError(text, words);
        if (!e.empty()) return e;
        for (const auto& [word, v] : choices)
          if (word == text) text = std::to_string(static_cast<std::underlying_type_t<Enum>>(v));
        return std::string();
      },
      "");
  CLI::Option* opt = cmd.add_option(name, value, description)->transform(to_number)->type_name(JoinChoices(words));
  std::string shown;
  if constexpr (std::is_same_v<T, Enum>) {
    for (const auto& [word, v] : choices)
      if (v == value) shown = word;
  } else if (value.has_value()) {
    for (const auto& [word, v] : choices)
      if (v == *value) shown = word;
  }
  opt->default_str(shown);
  return opt;
}

}  // namespace tessera
