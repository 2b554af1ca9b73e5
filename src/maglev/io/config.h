#pragma once
/// Scenario I/O: the TOML reader, `--set KEY=VALUE` overrides, cross-field validation and the
/// JSON / TOML / Markdown writers, all driven by the one registry `visitScenario` (io/params.h).

#include <toml++/toml.h>

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "maglev/io/scenario.h"

namespace maglev {

/// A bad scenario input; what() reads `FILE:LINE: key 'KEY': MESSAGE` (":LINE" and the key part
/// are left out when 0 / empty; `file` is "--set" for overrides).
struct ConfigError : std::runtime_error {
  /// Builds the error and its what() text from its parts.
  ConfigError(std::string in_file, int at_line, std::string for_key, std::string text);
  std::string file;     ///< scenario file name, or "--set"
  int line;             ///< 1-based line in `file`, 0 when not applicable
  std::string key;      ///< dotted key, empty when not applicable (parse error, missing file)
  std::string message;  ///< the message without the location prefix
};

/// A ConfigError on `key` of a scenario loaded by loadScenario(path, overrides), for a problem
/// found after loading (such as an unknown output column): blamed on the last --set of the key
/// if there is one, else on the key's line in the file (0 when the key is not in it).
ConfigError keyError(const std::string& path, const std::vector<std::string>& overrides,
                     const std::string& key, const std::string& message);

/// A toml++ parse error's message; for a key given twice, the key as its line writes it (toml++
/// 3.3 garbles quoted keys there). `text` is the parsed text.
std::string tomlErrorMessage(const toml::parse_error& e, std::string_view text);

/// Reads a TOML scenario file, applies `overrides` ("KEY=VALUE", in order), validates; throws
/// ConfigError.
Scenario loadScenario(const std::string& path, const std::vector<std::string>& overrides = {});

/// As loadScenario, from TOML text; `source_name` is the file name used in messages.
Scenario parseScenario(const std::string& toml_text, const std::string& source_name,
                       const std::vector<std::string>& overrides = {});

/// Defaults overridden by every key of `table` (type- and range-checked, not cross-validated).
Scenario scenarioFromToml(const toml::table& table, const std::string& source_name);

/// Sets one key from a TOML value: type check, then range check; throws ConfigError.
void setValue(Scenario& s, const std::string& key, const toml::node& value,
              const std::string& file = "--set", int line = 0);

/// Applies "KEY=VALUE": VALUE is a TOML value, or a bare string for choice/text keys, or a
/// comma-separated list for string-list keys; throws ConfigError (file "--set").
void applyOverride(Scenario& s, const std::string& key_eq_value);

/// The current value of one key as JSON; throws ConfigError for an unknown key.
nlohmann::json getValue(const Scenario& s, const std::string& key);

/// Cross-field checks (timing, gaps, run size, wavelengths); throws ConfigError naming the key.
void validateScenario(const Scenario& s, const std::string& file);

/// The files a run of `s` reads besides its scenario file: the CSV tables of the load time
/// functions of type "table" (load.force, load.pitch_moment, load.roll_moment).
std::vector<std::string> inputFiles(const Scenario& s);

/// Every key as nested JSON objects following the dotted keys.
nlohmann::json scenarioToJson(const Scenario& s);

/// A complete TOML file of `s` (every key, commented), read back exactly by loadScenario.
std::string scenarioToToml(const Scenario& s);

/// Markdown table `| key | default | unit | valid range | description |` of every key.
std::string keysMarkdown();

/// Every dotted key, in registry order (the [[fault]] list, key "fault", is not among them:
/// getValue, setValue and applyOverride take it as a whole list; faultKeys() names its fields).
std::vector<std::string> allKeys();

/// The fields of one [[fault]] entry as "fault[].kind", ... (for `maglev keys`).
std::vector<std::string> faultKeys();

/// The [[fault]] list as JSON: an array of {kind, unit, time, value, duration}.
nlohmann::json faultsToJson(const std::vector<FaultParams>& faults);

/// The control units' names of the scenario's plant ("unit"; "1L_front" .. "5R_rear"), as the
/// plants name them in metrics.json.
std::vector<std::string> unitNamesOf(const Scenario& s);

}  // namespace maglev
