#include "maglev/io/config.h"

#include "maglev/io/files.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string_view>
#include <utility>
#include <variant>

#include "maglev/io/params.h"
#include "maglev/load/time_function.h"

namespace maglev {

namespace {

/// What a key holds; choice and text both hold a std::string.
enum class Kind { real, integer, boolean, choice, text, strings };

/// The field a key is bound to, in one Scenario.
using Target = std::variant<double*, std::int64_t*, bool*, std::string*, std::vector<std::string>*>;

/// One registry entry (visitScenario's arguments) bound to the fields of one Scenario.
struct Param {
  std::string key;
  Kind kind = Kind::real;
  Target target;
  std::string unit;  // "-" = dimensionless, empty = not a number
  double min = 0.0;
  double max = 0.0;
  std::int64_t imin = 0;
  std::int64_t imax = 0;
  std::vector<std::string> options;
  std::string doc;
};

/// The visitor that flattens visitScenario into a list of Params: every other operation here
/// (reader, overrides, writers, docs) works on that list.
struct Binder {
  std::vector<Param> params;

  Param& add(std::string_view key, Kind kind, Target target, std::string_view doc) {
    Param& p = params.emplace_back();
    p.key = key;
    p.kind = kind;
    p.target = target;
    p.doc = doc;
    return p;
  }
  void real(std::string_view key, double& ref, std::string_view unit, double min, double max,
            std::string_view doc) {
    Param& p = add(key, Kind::real, &ref, doc);
    p.unit = unit;
    p.min = min;
    p.max = max;
  }
  void integer(std::string_view key, std::int64_t& ref, std::string_view unit, std::int64_t min,
               std::int64_t max, std::string_view doc) {
    Param& p = add(key, Kind::integer, &ref, doc);
    p.unit = unit;
    p.imin = min;
    p.imax = max;
  }
  void boolean(std::string_view key, bool& ref, std::string_view doc) {
    add(key, Kind::boolean, &ref, doc);
  }
  void choice(std::string_view key, std::string& ref,
              std::initializer_list<std::string_view> options, std::string_view doc) {
    add(key, Kind::choice, &ref, doc).options.assign(options.begin(), options.end());
  }
  void text(std::string_view key, std::string& ref, std::string_view doc) {
    add(key, Kind::text, &ref, doc);
  }
  void strings(std::string_view key, std::vector<std::string>& ref, std::string_view doc) {
    add(key, Kind::strings, &ref, doc);
  }
};

/// The registry bound to the fields of `s` (which must outlive the result).
std::vector<Param> bind(Scenario& s) {
  Binder binder;
  visitScenario(s, binder);
  return std::move(binder.params);
}

/// The registry bound to a default Scenario: metadata and defaults, never written.
const std::vector<Param>& registry() {
  static Scenario defaults;
  static const std::vector<Param> params = bind(defaults);
  return params;
}

/// The key of the [[fault]] list (not a field of the registry: a list of tables).
constexpr const char* kFaultKey = "fault";

/// The entry for `key` in `params`, or null.
template <class Params>
auto* findParam(Params& params, std::string_view key) {
  auto it =
      std::find_if(params.begin(), params.end(), [&](const Param& p) { return p.key == key; });
  return it == params.end() ? nullptr : &*it;
}

/// True if `key` names a table of the registry (a proper prefix of some key, e.g. "controller").
bool isTable(std::string_view key) {
  return std::any_of(registry().begin(), registry().end(), [&](const Param& p) {
    return p.key.size() > key.size() && p.key.compare(0, key.size(), key) == 0 &&
           p.key[key.size()] == '.';
  });
}

/// The usual std::visit helper: one lambda per alternative.
template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
template <class... F>
Overloaded(F...) -> Overloaded<F...>;

// ---- formatting --------------------------------------------------------------------------------

/// Shortest text that reads back as exactly `x`: fixed for 1e-5 <= |x| < 1e6 ("0.0001", "6000"),
/// else scientific ("1e-06", "1e+06").
std::string formatReal(double x) {
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof(buf), x, std::chars_format::scientific);
  const std::string_view sci(buf, static_cast<std::size_t>(res.ptr - buf));
  const auto e = sci.find('e');
  if (e != std::string_view::npos) {
    int exponent = 0;
    std::from_chars(sci.data() + e + (sci[e + 1] == '+' ? 2 : 1), sci.data() + sci.size(),
                    exponent);
    if (exponent >= -5 && exponent < 6) {
      res = std::to_chars(buf, buf + sizeof(buf), x, std::chars_format::fixed);
    }
  }
  return std::string(buf, res.ptr);
}

/// A TOML float literal (always with '.', 'e', "inf" or "nan" so that it stays a float).
std::string tomlFloat(double x) {
  std::string text = formatReal(x);
  if (text.find_first_of(".en") == std::string::npos) text += ".0";
  return text;
}

/// A TOML basic string literal, escaped.
std::string tomlString(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned>(c));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

/// `items` joined by `sep`, each passed through `fmt`.
template <class Range, class Fmt>
std::string join(const Range& items, std::string_view sep, Fmt fmt) {
  std::string out;
  for (const auto& item : items) {
    if (!out.empty()) out += sep;
    out += fmt(item);
  }
  return out;
}

std::string inQuotes(std::string_view s) { return "'" + std::string(s) + "'"; }

/// The value of `p` as a TOML literal.
std::string tomlLiteral(const Param& p) {
  return std::visit(
      Overloaded{
          [](const double* x) { return tomlFloat(*x); },
          [](const std::int64_t* x) { return std::to_string(*x); },
          [](const bool* x) { return std::string(*x ? "true" : "false"); },
          [](const std::string* x) { return tomlString(*x); },
          [](const std::vector<std::string>* x) { return "[" + join(*x, ", ", tomlString) + "]"; },
      },
      p.target);
}

/// The value of `p` as JSON.
nlohmann::json jsonValue(const Param& p) {
  return std::visit([](const auto* x) { return nlohmann::json(*x); }, p.target);
}

/// " A/m" for a unit, "" for none or dimensionless.
std::string unitSuffix(const Param& p) {
  return p.unit.empty() || p.unit == "-" ? std::string() : " " + p.unit;
}

/// The valid values of `p`, e.g. "[0, 1e+06]" or "pidsat | robustpi".
std::string validRange(const Param& p) {
  switch (p.kind) {
    case Kind::real:
      return "[" + formatReal(p.min) + ", " + formatReal(p.max) + "]";
    case Kind::integer:
      return "[" + std::to_string(p.imin) + ", " + std::to_string(p.imax) + "]";
    case Kind::boolean:
      return "true | false";
    case Kind::choice:
      return join(p.options, " | ", [](const std::string& o) { return o; });
    case Kind::text:
      return "any string";
    case Kind::strings:
      return "list of strings";
  }
  return {};
}

/// A TOML value for messages: `string "abc"`, `integer 3`, `an array`.
std::string describe(const toml::node& n) {
  if (const auto* v = n.as_string()) return "string " + tomlString(v->get());
  if (const auto* v = n.as_integer()) return "integer " + std::to_string(v->get());
  if (const auto* v = n.as_floating_point()) return "float " + formatReal(v->get());
  if (const auto* v = n.as_boolean())
    return std::string("boolean ") + (v->get() ? "true" : "false");
  if (n.is_array()) return "an array";
  if (n.is_table()) return "a table";
  return "a date or time";
}

// ---- suggestions -------------------------------------------------------------------------------

/// Optimal-string-alignment distance (Levenshtein plus adjacent transpositions).
std::size_t editDistance(std::string_view a, std::string_view b) {
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
  for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[a.size()][b.size()];
}

/// The candidate closest to `word` within `max_distance` edits (the earliest on ties), or null.
const std::string* closest(std::string_view word, const std::vector<std::string>& candidates,
                           std::size_t max_distance) {
  const std::string* best = nullptr;
  for (const std::string& c : candidates) {
    const std::size_t distance = editDistance(word, c);
    if (distance <= max_distance) {
      best = &c;
      max_distance = distance == 0 ? 0 : distance - 1;  // later ones must be strictly closer
    }
  }
  return best;
}

/// "; did you mean 'a'?" or "; did you mean one of 'a', 'b'?", or "" for no names.
std::string didYouMean(const std::vector<std::string>& names) {
  if (names.empty()) return {};
  if (names.size() == 1) return "; did you mean " + inQuotes(names[0]) + "?";
  return "; did you mean one of " + join(names, ", ", inQuotes) + "?";
}

/// The closest option to a misspelt choice value, as "; did you mean 'x'?" (or "").
std::string closestOption(std::string_view value, const std::vector<std::string>& options) {
  const std::string* best = closest(value, options, std::max<std::size_t>(1, value.size() / 3));
  return best ? didYouMean({*best}) : std::string();
}

/// The message for an unknown key: a key one edit away, else the keys with the same last part
/// (a key put in the wrong table), else a key a few edits away.
std::string unknownKeyMessage(std::string_view key) {
  const std::string message = "unknown key " + inQuotes(key);
  const std::vector<std::string> keys = allKeys();
  const std::string* best = closest(key, keys, 2 + key.size() / 10);
  if (best && editDistance(key, *best) <= 1) return message + didYouMean({*best});
  const std::string_view leaf = key.substr(key.rfind('.') + 1);
  std::vector<std::string> same_leaf;
  for (const std::string& k : keys) {
    if (std::string_view(k).substr(k.rfind('.') + 1) == leaf) same_leaf.push_back(k);
  }
  if (!same_leaf.empty()) return message + didYouMean(same_leaf);
  if (best) return message + didYouMean({*best});
  return message + " (`maglev keys` lists every key)";
}

// ---- reading -----------------------------------------------------------------------------------

/// Where a key's value came from.
struct Origin {
  std::string file;
  int line = 0;
};
using Origins = std::map<std::string, Origin, std::less<>>;

int lineOf(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

/// Throws the ConfigError for key `p` at `where`.
[[noreturn]] void raise(const Param& p, const Origin& where, const std::string& message) {
  throw ConfigError(where.file, where.line, p.key, message);
}

/// Type-checks and range-checks `n` against `p`, then stores it; throws ConfigError.
void assign(const Param& p, const toml::node& n, const Origin& where) {
  switch (p.kind) {
    case Kind::real: {
      std::optional<double> x;
      if (const auto* f = n.as_floating_point()) x = f->get();
      if (const auto* i = n.as_integer()) x = static_cast<double>(i->get());
      if (!x)
        raise(p, where,
              "expected a number" + (unitSuffix(p).empty() ? "" : " (" + p.unit + ")") + ", got " +
                  describe(n));
      if (!(*x >= p.min && *x <= p.max)) {
        raise(p, where,
              "value " + formatReal(*x) + " is out of range " + validRange(p) + unitSuffix(p));
      }
      *std::get<double*>(p.target) = *x;
      return;
    }
    case Kind::integer: {
      std::optional<std::int64_t> x;
      if (const auto* i = n.as_integer()) x = i->get();
      if (const auto* f = n.as_floating_point()) {
        const double d = f->get();  // accepted when integral-valued and representable
        if (std::isfinite(d) && d == std::trunc(d) && d >= -0x1p63 && d < 0x1p63) {
          x = static_cast<std::int64_t>(d);
        }
      }
      if (!x) raise(p, where, "expected an integer, got " + describe(n));
      if (*x < p.imin || *x > p.imax) {
        raise(p, where,
              "value " + std::to_string(*x) + " is out of range " + validRange(p) + unitSuffix(p));
      }
      *std::get<std::int64_t*>(p.target) = *x;
      return;
    }
    case Kind::boolean: {
      const auto* b = n.as_boolean();
      if (!b) raise(p, where, "expected true or false, got " + describe(n));
      *std::get<bool*>(p.target) = b->get();
      return;
    }
    case Kind::choice: {
      const auto* s = n.as_string();
      if (!s)
        raise(p, where,
              "expected one of " + join(p.options, ", ", inQuotes) + ", got " + describe(n));
      if (std::find(p.options.begin(), p.options.end(), s->get()) == p.options.end()) {
        raise(p, where,
              "value " + inQuotes(s->get()) + " is not one of " + join(p.options, ", ", inQuotes) +
                  closestOption(s->get(), p.options));
      }
      *std::get<std::string*>(p.target) = s->get();
      return;
    }
    case Kind::text: {
      const auto* s = n.as_string();
      if (!s) raise(p, where, "expected a string, got " + describe(n));
      *std::get<std::string*>(p.target) = s->get();
      return;
    }
    case Kind::strings: {
      const auto* a = n.as_array();
      if (!a) raise(p, where, "expected an array of strings, got " + describe(n));
      std::vector<std::string> items;
      for (std::size_t i = 0; i < a->size(); ++i) {
        const auto* s = (*a)[i].as_string();
        if (!s) {
          raise(p, where,
                "expected an array of strings, element " + std::to_string(i + 1) + " is " +
                    describe((*a)[i]));
        }
        items.push_back(s->get());
      }
      *std::get<std::vector<std::string>*>(p.target) = std::move(items);
      return;
    }
  }
}

/// The [[fault]] list from a TOML array of tables (a file's [[fault]] entries or a --set value
/// `[{kind = ..., ...}, ...]`): each entry's keys type- and range-checked by visitFault, the
/// required ones present. Messages name `fault[i].KEY` (i from 1).
std::vector<FaultParams> readFaults(const toml::node& node, const Origin& where) {
  const toml::array* list = node.as_array();
  if (!list) {
    throw ConfigError(where.file, where.line, "fault",
                      "expected an array of tables ([[fault]] entries, or [{kind = ..., unit = ..., "
                      "time = ...}] with --set), got " + describe(node));
  }
  std::vector<FaultParams> out;
  for (std::size_t i = 0; i < list->size(); ++i) {
    const std::string entry = "fault[" + std::to_string(i + 1) + "]";
    const toml::node& item = (*list)[i];
    const Origin at{where.file, lineOf(item) > 0 ? lineOf(item) : where.line};
    const toml::table* t = item.as_table();
    if (!t) throw ConfigError(at.file, at.line, entry, "expected a table, got " + describe(item));
    FaultParams f;
    Binder b;
    visitFault(f, b);
    std::vector<std::string> names;
    for (Param& p : b.params) {
      names.push_back(p.key);
      p.key = entry + "." + p.key;
    }
    std::set<std::string> given;
    for (auto&& [name, value] : *t) {
      const std::string key = entry + "." + std::string(name.str());
      const Param* p = findParam(b.params, key);
      if (!p) {
        throw ConfigError(at.file, lineOf(value) > 0 ? lineOf(value) : at.line, key,
                          "unknown key " + inQuotes(key) + " (a fault has " +
                              join(names, ", ", [](const std::string& n) { return n; }) + ")");
      }
      assign(*p, value, Origin{at.file, lineOf(value) > 0 ? lineOf(value) : at.line});
      given.insert(std::string(name.str()));
    }
    for (const char* required : {"kind", "unit", "time"}) {
      if (!given.count(required)) {
        throw ConfigError(at.file, at.line, entry + "." + required,
                          "missing: every fault needs kind, unit and time");
      }
    }
    if ((f.kind == "sensor_bias" || f.kind == "sensor_noise") && !given.count("value")) {
      throw ConfigError(at.file, at.line, entry + ".value",
                        "missing: a " + f.kind + " fault needs its value (" +
                            (f.kind == "sensor_bias" ? "the bias in m" : "the factor on sigma_g") + ")");
    }
    if (f.kind == "sensor_noise" && !(f.value > 0.0)) {
      throw ConfigError(at.file, at.line, entry + ".value",
                        "a sensor_noise fault's value (the factor on sigma_g) must be > 0, got " +
                            formatReal(f.value));
    }
    if (f.kind == "sensor_dropout" && !(f.duration > 0.0)) {
      throw ConfigError(at.file, at.line, entry + ".duration",
                        "a sensor_dropout fault needs duration > 0 s (the sensor reads 0 for it)");
    }
    out.push_back(f);
  }
  return out;
}

/// Reads every key of `table` (whose dotted path is `prefix`) into `params`; records origins.
/// The top level's "fault" (the [[fault]] list) goes to `faults`.
void readTable(std::vector<Param>& params, const toml::table& table, const std::string& prefix,
               const std::string& file, Origins& origins,
               std::vector<FaultParams>* faults = nullptr) {
  for (auto&& [name, node] : table) {
    const std::string key =
        prefix.empty() ? std::string(name.str()) : prefix + "." + std::string(name.str());
    const Origin where{file, lineOf(node)};
    if (prefix.empty() && key == "fault" && faults) {
      *faults = readFaults(node, where);
      origins[key] = where;
      continue;
    }
    const toml::table* sub = node.as_table();
    if (const Param* p = findParam(params, key)) {
      if (auto it = origins.find(key); it != origins.end()) {
        throw ConfigError(file, where.line, key,
                          "set twice (first at line " + std::to_string(it->second.line) + ")");
      }
      assign(*p, node, where);
      origins[key] = where;
    } else if (sub && (isTable(key) || !sub->empty())) {
      readTable(params, *sub, key, file, origins);  // in an unknown table, report the leaf key
    } else if (!sub && isTable(key)) {
      throw ConfigError(file, where.line, key, "expected a table, got " + describe(node));
    } else {
      throw ConfigError(file, where.line, key, unknownKeyMessage(key));
    }
  }
}

/// Defaults overridden by every key of `table`; records where each key was set.
Scenario readScenario(const toml::table& table, const std::string& file, Origins& origins) {
  Scenario s;
  std::vector<Param> params = bind(s);
  readTable(params, table, "", file, origins, &s.faults);
  return s;
}

/// `s` without leading and trailing blanks.
std::string trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  return std::string(s.substr(first, s.find_last_not_of(" \t") - first + 1));
}

/// `raw` as a one-entry table {v = raw}, read as TOML if it is a TOML value (else nullopt).
std::optional<toml::table> parseTomlValue(const std::string& raw) {
  try {
    toml::table t = toml::parse("v = " + raw);
    if (t.size() == 1 && t.contains("v")) return t;
  } catch (const toml::parse_error&) {
  }
  return std::nullopt;
}

/// The `--set` value for `p` as {v = value}: TOML if it parses as the right sort of value, else a
/// bare string (choice, text, numbers for the type error), a comma-separated list (strings), or a
/// number in a form TOML lacks (".5").
toml::table overrideValue(const Param& p, const std::string& raw) {
  std::optional<toml::table> parsed = parseTomlValue(raw);
  const toml::node* v = parsed ? parsed->get("v") : nullptr;
  toml::table out;
  switch (p.kind) {
    case Kind::choice:
    case Kind::text:
      if (v && v->is_string()) return std::move(*parsed);
      out.insert("v", raw);
      return out;
    case Kind::strings: {
      if (v && v->is_array()) return std::move(*parsed);
      const std::string list = v && v->is_string() ? v->as_string()->get() : raw;
      toml::array items;
      for (std::size_t begin = 0; begin < list.size();) {
        const std::size_t end = std::min(list.find(',', begin), list.size());
        items.push_back(trim(std::string_view(list).substr(begin, end - begin)));
        begin = end + 1;
      }
      out.insert("v", std::move(items));
      return out;
    }
    case Kind::real:
    case Kind::integer:
    case Kind::boolean: {
      if (v) return std::move(*parsed);
      double x = 0.0;
      const auto res = std::from_chars(raw.data(), raw.data() + raw.size(), x);
      if (p.kind == Kind::real && !raw.empty() && res.ec == std::errc() &&
          res.ptr == raw.data() + raw.size()) {
        out.insert("v", x);
      } else {
        out.insert("v", raw);
      }
      return out;
    }
  }
  return out;
}

/// Applies one "KEY=VALUE" override to `s`; returns the key.
std::string applyOne(Scenario& s, const std::string& key_eq_value) {
  const Origin where{"--set", 0};
  const auto eq = key_eq_value.find('=');
  if (eq == std::string::npos) {
    throw ConfigError(where.file, 0, "", "expected KEY=VALUE, got " + inQuotes(key_eq_value));
  }
  const std::string key = trim(std::string_view(key_eq_value).substr(0, eq));
  if (key.empty()) {
    throw ConfigError(where.file, 0, "",
                      "expected KEY=VALUE, the key is empty in " + inQuotes(key_eq_value));
  }
  if (key == kFaultKey) {
    const std::string raw = trim(std::string_view(key_eq_value).substr(eq + 1));
    const std::optional<toml::table> parsed = parseTomlValue(raw);
    if (!parsed) {
      throw ConfigError(where.file, 0, key,
                        "expected a TOML array of tables, e.g. fault=[{kind=\"amplifier_off\", "
                        "unit=\"1L_front\", time=5.0}], got " + inQuotes(raw));
    }
    s.faults = readFaults(*parsed->get("v"), where);
    return key;
  }
  std::vector<Param> params = bind(s);
  const Param* p = findParam(params, key);
  if (!p) throw ConfigError(where.file, 0, key, unknownKeyMessage(key));
  const std::string raw = trim(std::string_view(key_eq_value).substr(eq + 1));
  if (p->kind == Kind::real || p->kind == Kind::integer) {
    // A number too large (or too small) for a double: say so, not "got string".
    double x = 0.0;
    const auto res = std::from_chars(raw.data(), raw.data() + raw.size(), x);
    if (res.ec == std::errc::result_out_of_range && res.ptr == raw.data() + raw.size()) {
      const std::size_t e = raw.find_first_of("eE");
      const bool tiny = e != std::string::npos && e + 1 < raw.size() && raw[e + 1] == '-';
      raise(*p, where, "value " + raw + (tiny ? " underflows" : " overflows") +
                           " a double; valid range " + validRange(*p) + unitSuffix(*p));
    }
  }
  const toml::table value = overrideValue(*p, raw);
  assign(*p, *value.get("v"), where);
  return key;
}

// ---- validation --------------------------------------------------------------------------------

/// A failed cross-field check: the keys involved (the first is blamed by default) and why.
struct Violation {
  std::vector<std::string> keys;
  std::string message;
};

/// "sim.dt = 0.0001 s".
std::string show(std::string_view key, double x, std::string_view unit = "") {
  return std::string(key) + " = " + formatReal(x) + (unit.empty() ? "" : " " + std::string(unit));
}

/// A count to 3 significant digits ("1.5e+13"), for sizes in messages.
std::string roughly(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", x);
  return b;
}

/// True if a is n * b for an integer n >= 1, within 1e-9 relative.
bool isMultiple(double a, double b) {
  const double ratio = a / b;
  const double n = std::round(ratio);
  return n >= 1.0 && std::abs(ratio - n) <= 1e-9 * ratio;
}

/// How many periods b it takes to cover a (ceil(a / b), forgiving 1e-9 relative of rounding).
double countOf(double a, double b) {
  const double ratio = a / b;
  return std::ceil(ratio - 1e-9 * ratio);
}

/// The elastic guideway's cross-field checks (SPEC 12; guideway/spans.h): the row must lie on
/// the track the run traverses, the spans the coils cover at once must fit the state's slots
/// with one to spare, and RK4 must resolve the highest mode.
std::optional<Violation> guidewayViolation(const Scenario& s) {
  const GuidewayParams& g = s.guideway;
  if (g.type != "spans") return std::nullopt;
  using V = Violation;
  // The coils' extent about the reference point (plant/vehicle.cc: bogies at (2 - j) spacing,
  // coils at (1.5 - k) pitch; the single point's coils sit on it).
  const bool vehicle = s.sim.plant == "vehicle";
  const double half = vehicle ? 2.0 * s.vehicle.bogie_spacing + 1.5 * s.vehicle.coil_pitch : 0.0;
  const double v = s.track.speed;
  const double x_start = s.track.start_position + v * (0.0 - s.track.start_time);
  const double x_end = s.track.start_position + v * (s.sim.duration - s.track.start_time);
  const double front = std::max(x_start, x_end) + half, rear = std::min(x_start, x_end) - half;
  if (g.first_pier > front) {
    return V{{"guideway.first_pier", "track.start_position", "track.speed", "sim.duration"},
             show("guideway.first_pier", g.first_pier, "m") +
                 " lies beyond the track this run traverses (its coils reach at most " +
                 formatReal(front) + " m): no coil would ever be on a span"};
  }
  if (g.span_count > 0) {
    const double row_end = g.first_pier + static_cast<double>(g.span_count) * g.span_length;
    if (row_end < rear) {
      return V{{"guideway.span_count", "guideway.first_pier", "guideway.span_length"},
               "the row of " + std::to_string(g.span_count) + " spans from " +
                   show("guideway.first_pier", g.first_pier, "m") + " ends at " + formatReal(row_end) +
                   " m, behind the track this run traverses (its coils start at " +
                   formatReal(rear) + " m): no coil would ever be on a span"};
    }
  }
  // Spans touched at once (during one step) <= the loaded slots: floor((2 half + v dt) / L) + 2.
  constexpr int kLoaded = 4;  // guideway::kLoaded (a test checks that the two agree)
  const double covered = std::floor((2.0 * half + std::abs(v) * s.sim.dt) / g.span_length) + 2.0;
  if (covered > kLoaded) {
    return V{{"guideway.span_length"},
             show("guideway.span_length", g.span_length, "m") + " is too short for this vehicle: its coils (" +
                 formatReal(2.0 * half) + " m from first to last) would cover up to " +
                 formatReal(covered) + " spans at once, and the state holds " +
                 std::to_string(kLoaded) + "; use spans longer than " +
                 formatReal(2.0 * half / (kLoaded - 1)) + " m"};
  }
  // The highest mode against the step: omega_N dt <= 0.5. The modes themselves are advanced
  // exactly (Spans::endStep), but inside a step the plant reads the deflection from its
  // second-order Taylor predictor, whose error grows as (omega dt)^3 / 6 (2 % of that mode's
  // motion at 0.5).
  const double n = static_cast<double>(g.modes), k = n * 3.14159265358979323846 / g.span_length;
  const double omega = k * k * std::sqrt(g.bending_stiffness / g.mass_per_length);
  if (omega * s.sim.dt > 0.5) {
    return V{{"guideway.modes", "guideway.bending_stiffness", "sim.dt"},
             "the guideway's highest mode (n = " + std::to_string(g.modes) + ", " +
                 formatReal(omega / (2.0 * 3.14159265358979323846)) + " Hz) is too fast for " +
                 show("sim.dt", s.sim.dt, "s") + ": omega_N dt = " + formatReal(omega * s.sim.dt) +
                 " exceeds 0.5; use fewer guideway.modes, a smaller sim.dt, or a softer girder"};
  }
  return std::nullopt;
}

/// The first cross-field check that `s` fails, if any.
std::optional<Violation> firstViolation(const Scenario& s) {
  const SimParams& sim = s.sim;
  const ContactParams& contact = s.contact;
  const ForceParams& force = s.force;
  const IrregularityParams& irr = s.track.irregularity;
  const CurveParams& curve = s.track.curve;
  const OutputParams& out = s.output;
  using V = Violation;

  if (sim.dt > sim.control_period) {
    return V{{"sim.dt", "sim.control_period"},
             show("sim.dt", sim.dt, "s") + " must not exceed " +
                 show("sim.control_period", sim.control_period, "s")};
  }
  if (!isMultiple(sim.control_period, sim.dt)) {
    return V{{"sim.control_period", "sim.dt"},
             show("sim.control_period", sim.control_period, "s") +
                 " must be an integer multiple of " + show("sim.dt", sim.dt, "s")};
  }
  if (!isMultiple(out.every, sim.dt)) {
    return V{{"output.every", "sim.dt"},
             show("output.every", out.every, "s") + " must be an integer multiple of " +
                 show("sim.dt", sim.dt, "s")};
  }
  if (sim.duration < sim.control_period) {
    return V{{"sim.duration", "sim.control_period"},
             show("sim.duration", sim.duration, "s") + " is shorter than one control period, " +
                 show("sim.control_period", sim.control_period, "s")};
  }
  if (sim.metrics_from >= sim.duration) {
    return V{{"sim.metrics_from", "sim.duration"},
             show("sim.metrics_from", sim.metrics_from, "s") +
                 " must be before the end of the run, " + show("sim.duration", sim.duration, "s")};
  }
  if (const double steps = countOf(sim.duration, sim.dt); steps > sim.max_steps) {
    return V{{"sim.duration", "sim.dt", "sim.max_steps"},
             show("sim.duration", sim.duration, "s") + " at " + show("sim.dt", sim.dt, "s") +
                 " needs " + formatReal(steps) + " steps, more than " +
                 show("sim.max_steps", sim.max_steps) + "; raise sim.max_steps to allow it"};
  }
  if (const double rows = countOf(sim.duration, out.every); rows > out.max_rows) {
    return V{{"sim.duration", "output.every", "output.max_rows"},
             show("sim.duration", sim.duration, "s") + " at " +
                 show("output.every", out.every, "s") + " gives " + formatReal(rows) +
                 " rows, more than " + show("output.max_rows", out.max_rows) +
                 "; raise output.max_rows to allow it"};
  }
  if (force.fit_gap_min >= force.fit_gap_max) {
    return V{{"force.fit_gap_min", "force.fit_gap_max"},
             show("force.fit_gap_min", force.fit_gap_min, "m") + " must be below " +
                 show("force.fit_gap_max", force.fit_gap_max, "m")};
  }
  const std::string fit_domain = "the fit domain [force.fit_gap_min, force.fit_gap_max] = [" +
                                 formatReal(force.fit_gap_min) + ", " +
                                 formatReal(force.fit_gap_max) + "] m";
  if (sim.target_gap < force.fit_gap_min || sim.target_gap > force.fit_gap_max) {
    return V{{"sim.target_gap", "force.fit_gap_min", "force.fit_gap_max"},
             show("sim.target_gap", sim.target_gap, "m") + " is outside " + fit_domain};
  }
  if ((sim.initial_gap < force.fit_gap_min || sim.initial_gap > force.fit_gap_max) &&
      sim.initial_gap != contact.skid_gap) {
    return V{{"sim.initial_gap", "force.fit_gap_min", "force.fit_gap_max"},
             show("sim.initial_gap", sim.initial_gap, "m") + " is outside " + fit_domain +
                 " and differs from " + show("contact.skid_gap", contact.skid_gap, "m")};
  }
  const std::string contact_gaps = "(contact.rail_gap, contact.skid_gap) = (" +
                                   formatReal(contact.rail_gap) + ", " +
                                   formatReal(contact.skid_gap) + ") m";
  if (!(sim.target_gap > contact.rail_gap && sim.target_gap < contact.skid_gap)) {
    return V{
        {"sim.target_gap", "contact.rail_gap", "contact.skid_gap"},
        show("sim.target_gap", sim.target_gap, "m") + " must lie strictly inside " + contact_gaps};
  }
  if (!(sim.initial_gap > contact.rail_gap && sim.initial_gap <= contact.skid_gap)) {
    return V{{"sim.initial_gap", "contact.rail_gap", "contact.skid_gap"},
             show("sim.initial_gap", sim.initial_gap, "m") + " must lie inside " + contact_gaps +
                 ", the skid gap included (the skids hold the gap at or below it)"};
  }
  if (irr.wavelength_min >= irr.wavelength_max) {
    return V{{"track.irregularity.wavelength_min", "track.irregularity.wavelength_max"},
             show("track.irregularity.wavelength_min", irr.wavelength_min, "m") +
                 " must be below " +
                 show("track.irregularity.wavelength_max", irr.wavelength_max, "m")};
  }
  if (irr.type == "random" && irr.grid > irr.wavelength_min / 2.0) {
    return V{{"track.irregularity.grid", "track.irregularity.wavelength_min"},
             show("track.irregularity.grid", irr.grid, "m") + " must be at most half of " +
                 show("track.irregularity.wavelength_min", irr.wavelength_min, "m") +
                 " (two samples per shortest wave)"};
  }
  if (irr.type == "random") {
    // The setup's work, bounded as sim.max_steps bounds the loop's: the synthesis sums every band
    // at every grid node the run's track spans (at least speed x duration; a second rail with
    // "independent" doubles it).
    const double nodes = std::ceil(s.track.speed * sim.duration / irr.grid) + 1.0;
    const double terms = nodes * static_cast<double>(irr.bands) * (irr.rails == "independent" ? 2.0 : 1.0);
    if (terms > irr.max_terms) {
      return V{{"track.irregularity.bands", "track.irregularity.grid", "sim.duration", "track.speed",
                "track.irregularity.max_terms"},
               "the random profile needs about " + roughly(terms) + " terms to make (" +
                   roughly(nodes) + " grid nodes of track.speed x sim.duration / " +
                   show("track.irregularity.grid", irr.grid, "m") + ", x " +
                   std::to_string(irr.bands) + " bands" +
                   (irr.rails == "independent" ? ", x 2 rails" : "") + "), more than " +
                   show("track.irregularity.max_terms", irr.max_terms) +
                   "; raise track.irregularity.max_terms to allow it (docs/reliability.md, "
                   "resource limits)"};
    }
  }
  if (curve.type == "vertical" && curve.transition_length / curve.radius > 0.2) {
    return V{{"track.curve.transition_length", "track.curve.radius"},
             "the grade track.curve.transition_length / track.curve.radius = " +
                 formatReal(curve.transition_length / curve.radius) +
                 " exceeds 0.2 (the parabolic curve assumes small slopes)"};
  }
  const bool vehicle = sim.plant == "vehicle";
  const LoadParams& load = s.load;
  if (!vehicle) {
    for (const char* t : {"load.pitch_moment", "load.roll_moment"}) {
      const TimeFunctionParams& f = std::string(t) == "load.pitch_moment" ? load.pitch_moment : load.roll_moment;
      if (f.type != "none")
        return V{{std::string(t) + ".type", "sim.plant"},
                 std::string(t) + " acts on the car body: the single point has none (use load.force)"};
    }
  }
  for (const auto& [t, f] : {std::pair<const char*, const TimeFunctionParams*>{"load.force", &load.force},
                             {"load.pitch_moment", &load.pitch_moment},
                             {"load.roll_moment", &load.roll_moment}}) {
    if (f->type == "table" && f->table.empty())
      return V{{std::string(t) + ".table", std::string(t) + ".type"},
               std::string(t) + ".type = \"table\" needs " + t + ".table, a CSV file of (t, value) rows"};
  }
  if (load.payload_mass != 0.0) {
    // The loaded body's mass matrix M_0 + m_p J J^T must stay positive definite (a negative
    // payload lightens the body).
    double margin = 0.0;
    if (vehicle) {
      const VehicleParams& veh = s.vehicle;
      margin = 1.0 + load.payload_mass * (1.0 / veh.body_mass +
                                          load.payload_y * load.payload_y / veh.body_inertia_roll +
                                          load.payload_x * load.payload_x / veh.body_inertia_pitch);
    } else {
      margin = 1.0 + load.payload_mass / s.single_point.mass;
    }
    if (!(margin > 0.05)) {
      return V{{"load.payload_mass"},
               show("load.payload_mass", load.payload_mass, "kg") +
                   " leaves the loaded body without (or nearly without) inertia at that point: "
                   "a negative payload must stay well above minus the body's mass"};
    }
  }
  {
    const std::vector<std::string> units = unitNamesOf(s);
    for (std::size_t i = 0; i < s.faults.size(); ++i) {
      const FaultParams& f = s.faults[i];
      if (std::find(units.begin(), units.end(), f.unit) == units.end()) {
        const std::string shown = units.size() == 1 ? "'unit'" : "'1L_front', '1L_rear', ..., '5R_rear'";
        const std::string* best = closest(f.unit, units, 3);
        return V{{"fault[" + std::to_string(i + 1) + "].unit"},
                 "no unit " + inQuotes(f.unit) + " on the " + sim.plant + " (units: " + shown + ")" +
                     (best ? didYouMean({*best}) : std::string())};
      }
    }
  }
  const ActuatorParams& act = s.actuator;
  if (act.current_loop == "p" && act.type != "ideal" && !(act.loop_kp > 0.0)) {
    return V{{"actuator.loop_kp", "actuator.current_loop"},
             "actuator.current_loop = \"p\" (voltage control) needs its gain: set "
             "actuator.loop_kp > 0 V/A (e.g. 100)"};
  }
  if (std::optional<Violation> g = guidewayViolation(s)) return g;
  if (out.columns.empty() || std::any_of(out.columns.begin(), out.columns.end(),
                                         [](const std::string& c) { return c.empty(); })) {
    return V{{"output.columns"},
             "output.columns must name at least one column (or \"default\"), "
             "and no name may be empty"};
  }
  // Last, as it reads files: a load table must be a readable regular file of (t, value) rows.
  for (const auto& [t, f] : {std::pair<const char*, const TimeFunctionParams*>{"load.force", &s.load.force},
                             {"load.pitch_moment", &s.load.pitch_moment},
                             {"load.roll_moment", &s.load.roll_moment}}) {
    if (f->type != "table") continue;
    try {
      (void)load::readTable(f->table);
    } catch (const std::invalid_argument& e) {
      return V{{std::string(t) + ".table", std::string(t) + ".type"}, e.what()};
    }
  }
  return std::nullopt;
}

/// The what() text "FILE:LINE: key 'KEY': MESSAGE" (parts left out when not applicable, and the
/// key part when the message already quotes the key).
std::string formatError(const std::string& file, int line, const std::string& key,
                        const std::string& message) {
  std::string out = file;
  if (line > 0) out += ":" + std::to_string(line);
  if (!out.empty()) out += ": ";
  if (!key.empty() && message.find(inQuotes(key)) == std::string::npos)
    out += "key " + inQuotes(key) + ": ";
  return out + message;
}

}  // namespace

ConfigError::ConfigError(std::string in_file, int at_line, std::string for_key, std::string text)
    : std::runtime_error(formatError(in_file, at_line, for_key, text)),
      file(std::move(in_file)),
      line(at_line),
      key(std::move(for_key)),
      message(std::move(text)) {}

Scenario scenarioFromToml(const toml::table& table, const std::string& source_name) {
  Origins origins;
  return readScenario(table, source_name, origins);
}

std::string tomlErrorMessage(const toml::parse_error& e, std::string_view text) {
  std::string what(e.description());
  const auto redefine = what.find("cannot redefine existing");
  if (redefine == std::string::npos) return what;
  // toml++ 3.3 garbles a quoted key here ('"sisim.duration" '): name the key as the line writes it.
  std::size_t begin = 0;
  for (std::size_t line = 1; line < e.source().begin.line && begin != std::string_view::npos; ++line) {
    begin = text.find('\n', begin);
    if (begin != std::string_view::npos) ++begin;
  }
  if (begin == std::string_view::npos) return what;
  std::string_view row = text.substr(begin, text.find('\n', begin) - begin);
  row = row.substr(0, row.find('='));
  const std::string key = trim(row);
  if (key.empty()) return what;
  return what.substr(0, redefine) + "the key " + key +
         " is already set above (a TOML key may be given once; write it once, or once quoted and "
         "never also in its table)";
}

Scenario parseScenario(const std::string& toml_text, const std::string& source_name,
                       const std::vector<std::string>& overrides) {
  toml::table table;
  try {
    table = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    throw ConfigError(source_name, static_cast<int>(e.source().begin.line), "",
                      tomlErrorMessage(e, toml_text));
  }
  Origins origins;
  Scenario s = readScenario(table, source_name, origins);
  // A CSV table named in the file is relative to the file's folder (as a sweep's base is).
  const std::filesystem::path folder = std::filesystem::path(source_name).parent_path();
  for (const auto& [key, path] : {std::pair<const char*, std::string*>{"load.force.table", &s.load.force.table},
                                  {"load.pitch_moment.table", &s.load.pitch_moment.table},
                                  {"load.roll_moment.table", &s.load.roll_moment.table}}) {
    if (origins.count(key) && !path->empty() && std::filesystem::path(*path).is_relative() &&
        !folder.empty())
      *path = (folder / *path).string();
  }
  for (const std::string& o : overrides) origins[applyOne(s, o)] = Origin{"--set", 0};
  if (std::optional<Violation> v = firstViolation(s)) {
    // Blame the first key involved that the user set (the last place it was set), else the first.
    for (const std::string& key : v->keys) {
      if (auto it = origins.find(key); it != origins.end()) {
        throw ConfigError(it->second.file, it->second.line, key, v->message);
      }
    }
    throw ConfigError(source_name, 0, v->keys.front(), v->message);
  }
  return s;
}

Scenario loadScenario(const std::string& path, const std::vector<std::string>& overrides) {
  std::string text;
  try {
    text = io::readRegularFile(path);  // a regular file only: never a directory or a FIFO
  } catch (const io::InputError& e) {
    const std::string why = e.reason.rfind("cannot open: ", 0) == 0 ? e.reason.substr(13) : e.reason;
    throw ConfigError(path, 0, "", "cannot open scenario file: " + why);
  }
  return parseScenario(text, path, overrides);
}

ConfigError keyError(const std::string& path, const std::vector<std::string>& overrides,
                     const std::string& key, const std::string& message) {
  for (auto it = overrides.rbegin(); it != overrides.rend(); ++it) {  // the last --set wins
    const auto eq = it->find('=');
    if (eq != std::string::npos && trim(std::string_view(*it).substr(0, eq)) == key) {
      return ConfigError("--set", 0, key, message);
    }
  }
  int line = 0;
  try {
    const toml::table t = toml::parse_file(path);
    if (const toml::node* n = t.at_path(key).node()) line = lineOf(*n);
  } catch (const std::exception&) {
    // The file loaded a moment ago; if it cannot be read again, report without a line.
  }
  return ConfigError(path, line, key, message);
}

void setValue(Scenario& s, const std::string& key, const toml::node& value, const std::string& file,
              int line) {
  if (key == kFaultKey) {
    s.faults = readFaults(value, Origin{file, line});
    return;
  }
  std::vector<Param> params = bind(s);
  const Param* p = findParam(params, key);
  if (!p) throw ConfigError(file, line, key, unknownKeyMessage(key));
  assign(*p, value, Origin{file, line});
}

void applyOverride(Scenario& s, const std::string& key_eq_value) { applyOne(s, key_eq_value); }

nlohmann::json getValue(const Scenario& s, const std::string& key) {
  if (key == kFaultKey) return faultsToJson(s.faults);
  Scenario copy = s;
  const std::vector<Param> params = bind(copy);
  const Param* p = findParam(params, key);
  if (!p) throw ConfigError("", 0, key, unknownKeyMessage(key));
  return jsonValue(*p);
}

void validateScenario(const Scenario& s, const std::string& file) {
  if (std::optional<Violation> v = firstViolation(s)) {
    throw ConfigError(file, 0, v->keys.front(), v->message);
  }
}

std::vector<std::string> inputFiles(const Scenario& s) {
  std::vector<std::string> files;
  for (const TimeFunctionParams* f : {&s.load.force, &s.load.pitch_moment, &s.load.roll_moment})
    if (f->type == "table") files.push_back(f->table);
  return files;
}

nlohmann::json scenarioToJson(const Scenario& s) {
  Scenario copy = s;
  nlohmann::json root = nlohmann::json::object();
  for (const Param& p : bind(copy)) {
    nlohmann::json* node = &root;
    std::size_t begin = 0;
    for (std::size_t dot = p.key.find('.'); dot != std::string::npos;
         dot = p.key.find('.', begin)) {
      node = &(*node)[p.key.substr(begin, dot - begin)];
      begin = dot + 1;
    }
    (*node)[p.key.substr(begin)] = jsonValue(p);
  }
  root[kFaultKey] = faultsToJson(s.faults);
  return root;
}

nlohmann::json faultsToJson(const std::vector<FaultParams>& faults) {
  nlohmann::json out = nlohmann::json::array();
  for (FaultParams f : faults) {
    Binder b;
    visitFault(f, b);
    nlohmann::json e = nlohmann::json::object();
    for (const Param& p : b.params) e[p.key] = jsonValue(p);
    out.push_back(e);
  }
  return out;
}

std::string scenarioToToml(const Scenario& s) {
  Scenario copy = s;
  std::string out = "# Resolved maglev scenario: every key (`maglev keys` documents them).\n";
  std::string table;  // the current [table]; the visitor keeps each table's keys together
  for (const Param& p : bind(copy)) {
    const auto dot = p.key.rfind('.');
    const std::string key_table = dot == std::string::npos ? "" : p.key.substr(0, dot);
    if (key_table != table) {
      table = key_table;
      out += "\n[" + table + "]\n";
    }
    const std::string unit = unitSuffix(p).empty() ? "" : p.unit + ", ";
    out += p.key.substr(dot + 1) + " = " + tomlLiteral(p) + "  # " + unit + validRange(p) + ": " +
           p.doc + "\n";
  }
  for (FaultParams f : s.faults) {
    out += "\n[[fault]]\n";
    Binder b;
    visitFault(f, b);
    for (const Param& p : b.params) out += p.key + " = " + tomlLiteral(p) + "\n";
  }
  return out;
}

std::string keysMarkdown() {
  auto cell = [](std::string_view text) {  // a table cell: '|' escaped
    std::string out;
    for (const char c : text) {
      if (c == '|') out += '\\';
      out += c;
    }
    return out;
  };
  std::string out = "| key | default | unit | valid range | description |\n|---|---|---|---|---|\n";
  for (const Param& p : registry()) {
    out += "| `" + p.key + "` | `" + cell(tomlLiteral(p)) + "` | " + cell(p.unit) + " | " +
           cell(validRange(p)) + " | " + cell(p.doc) + " |\n";
  }
  // The [[fault]] list: no entry by default; each entry's keys.
  FaultParams f;
  Binder b;
  visitFault(f, b);
  for (const Param& p : b.params) {
    out += "| `fault[]." + p.key + "` | - | " + cell(p.unit) + " | " + cell(validRange(p)) +
           " | " + cell(p.doc) + " |\n";
  }
  return out;
}

std::vector<std::string> unitNamesOf(const Scenario& s) {
  if (s.sim.plant != "vehicle") return {"unit"};
  std::vector<std::string> names;
  for (int u = 0; u < 20; ++u) {
    const int m = u / 2;  // module m = 2 j + side: bogie j + 1, side L/R (plant/vehicle.cc)
    names.push_back(std::to_string(m / 2 + 1) + (m % 2 == 0 ? "L" : "R") + (u % 2 == 0 ? "_front" : "_rear"));
  }
  return names;
}

std::vector<std::string> faultKeys() {
  FaultParams f;
  Binder b;
  visitFault(f, b);
  std::vector<std::string> keys;
  for (const Param& p : b.params) keys.push_back("fault[]." + p.key);
  return keys;
}

std::vector<std::string> allKeys() {
  std::vector<std::string> keys;
  for (const Param& p : registry()) keys.push_back(p.key);
  return keys;
}

}  // namespace maglev
