// libFuzzer target: scenario text (TOML) and `--set` overrides -> Scenario (docs/reliability.md).
//
// Input: TOML text, optionally followed by a line "%%" and then one `--set KEY=VALUE` override
// per line. Properties checked on every input:
//  1. parseScenario either returns a Scenario or throws ConfigError, never anything else (an
//     escaping exception aborts, which libFuzzer reports as a crash), and never crashes, hangs,
//     leaks or hits undefined behaviour (AddressSanitizer + UndefinedBehaviorSanitizer);
//  2. a ConfigError's what() starts with the file it names ("fuzz.toml" or "--set");
//  3. an accepted Scenario passes validateScenario, its JSON (as written into metrics.json) can be
//     serialised, and its resolved TOML (scenarioToToml) reads back to exactly the same Scenario.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "maglev/io/config.h"

namespace {

[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "scenario_fuzzer: property violated: %s\n%s\n", what, detail.c_str());
  std::abort();
}

/// Strict UTF-8 (no overlong forms, no surrogates, at most U+10FFFF).
bool validUtf8(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    std::size_t n = 0;
    std::uint32_t cp = 0;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xE0) == 0xC0) {
      n = 1, cp = c & 0x1Fu;
    } else if ((c & 0xF0) == 0xE0) {
      n = 2, cp = c & 0x0Fu;
    } else if ((c & 0xF8) == 0xF0) {
      n = 3, cp = c & 0x07u;
    } else {
      return false;
    }
    for (std::size_t k = 1; k <= n; ++k) {
      if (i + k >= s.size()) return false;
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (d & 0x3Fu);
    }
    static constexpr std::uint32_t kMin[] = {0, 0x80, 0x800, 0x10000};
    if (cp < kMin[n] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += n + 1;
  }
  return true;
}

/// True if `text` holds a code point that toml++ 3.3.0 (Debian 12) cannot classify: its generated
/// is_non_ascii_horizontal_whitespace() reaches __builtin_unreachable() for U+00A1..U+0499,
/// U+2D2E..U+3127 and U+FB06..U+FEFE (but U+3000) when the parser asks whether one is whitespace
/// (upstream issues marzer/tomlplusplus#190 and #295, fixed there by PR #305). That is undefined
/// behaviour in the third-party parser, not in our code (docs/reliability.md), so such inputs are
/// skipped rather than reported again and again.
bool hasTomlUnclassifiableCodePoint(std::string_view text) {
  for (std::size_t i = 0; i + 1 < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    std::uint32_t cp = 0;
    if ((c & 0xE0) == 0xC0) {
      cp = ((c & 0x1Fu) << 6) | (static_cast<unsigned char>(text[i + 1]) & 0x3Fu);
    } else if ((c & 0xF0) == 0xE0 && i + 2 < text.size()) {
      cp = ((c & 0x0Fu) << 12) | ((static_cast<unsigned char>(text[i + 1]) & 0x3Fu) << 6) |
           (static_cast<unsigned char>(text[i + 2]) & 0x3Fu);
    } else {
      continue;
    }
    if ((cp >= 0xA1 && cp <= 0x499) || (cp >= 0x2D2E && cp <= 0x3127 && cp != 0x3000) ||
        (cp >= 0xFB06 && cp <= 0xFEFE))
      return true;
  }
  return false;
}

/// True if every string of the scenario is valid UTF-8 (a TOML file can hold nothing else).
bool stringsAreUtf8(const maglev::Scenario& s) {
  if (!validUtf8(s.name)) return false;
  for (const auto& c : s.output.columns)
    if (!validUtf8(c)) return false;
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  std::string toml_text(input);
  std::vector<std::string> overrides;
  if (const auto sep = input.find("\n%%\n"); sep != std::string_view::npos) {
    toml_text = std::string(input.substr(0, sep + 1));
    std::string_view rest = input.substr(sep + 4);
    while (!rest.empty()) {
      const auto nl = rest.find('\n');
      overrides.emplace_back(rest.substr(0, nl));
      rest.remove_prefix(nl == std::string_view::npos ? rest.size() : nl + 1);
    }
  }

  if (hasTomlUnclassifiableCodePoint(toml_text)) return 0;

  maglev::Scenario s;
  try {
    s = maglev::parseScenario(toml_text, "fuzz.toml", overrides);
  } catch (const maglev::ConfigError& e) {
    const std::string what = e.what();
    if (what.rfind(e.file, 0) != 0 || (e.file != "fuzz.toml" && e.file != "--set"))
      fail("ConfigError does not start with its file", what);
    return 0;
  }

  try {
    maglev::validateScenario(s, "fuzz.toml");
  } catch (const maglev::ConfigError& e) {
    fail("an accepted scenario fails validateScenario", e.what());
  }
  const nlohmann::json j = maglev::scenarioToJson(s);
  // As metrics.json is written (sim/run.cc): must not throw, whatever bytes the strings hold.
  (void)j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace);
  // Known limitation (docs/reliability.md): `--set` takes a text value's bytes as they are, and
  // bytes that are not UTF-8 cannot be written as TOML; the round trip is checked otherwise.
  if (!stringsAreUtf8(s)) return 0;
  const std::string resolved = maglev::scenarioToToml(s);
  try {
    const maglev::Scenario back = maglev::parseScenario(resolved, "resolved.toml");
    if (maglev::scenarioToJson(back) != j)
      fail("scenarioToToml does not read back to the same scenario", resolved);
  } catch (const maglev::ConfigError& e) {
    fail("scenarioToToml output is rejected", std::string(e.what()) + "\n" + resolved);
  }
  return 0;
}
