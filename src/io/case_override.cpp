// --set overrides merged into a parsed case (case_reader.hpp).
#include <cstdint>
#include <vector>

#include "io/case_reader.hpp"

namespace spmode {

using casetext::clip;
using casetext::fmt_string_short;

namespace {

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t");
  return std::string(s.substr(b, e - b + 1));
}

// True when `s` is valid UTF-8 without control characters (tab aside), i.e. text a TOML
// basic string can hold after escaping only quotes and backslashes.
bool plain_text(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      if ((c < 0x20 && c != '\t') || c == 0x7f) return false;
      ++i;
      continue;
    }
    // Lead byte: the sequence's length and the smallest code point it may encode.
    const int len = c >= 0xF0 && c <= 0xF4 ? 4 : c >= 0xE0 ? 3 : c >= 0xC2 && c < 0xE0 ? 2 : 0;
    if (len == 0 || i + len > s.size()) return false;
    std::uint32_t cp = c & (0x7F >> len);
    for (int k = 1; k < len; ++k) {
      const auto b = static_cast<unsigned char>(s[i + k]);
      if ((b & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (b & 0x3F);
    }
    if ((len == 3 && cp < 0x800) || (len == 4 && (cp < 0x10000 || cp > 0x10FFFF)) ||
        (cp >= 0xD800 && cp <= 0xDFFF))
      return false;
    i += len;
  }
  return true;
}

}  // namespace

void apply_override(toml::table& root, const std::string& text, Context& ctx) {
  const std::string shown = "--set " + clip(text);
  if (text.size() > kMaxCaseFileBytes)
    throw CaseError(shown + ": longer than " + std::to_string(kMaxCaseFileBytes) +
                    " bytes, the limit of a case file");
  const auto eq = text.find('=');
  const std::string key = eq == std::string::npos ? std::string() : trim(text.substr(0, eq));
  const std::string value = eq == std::string::npos ? std::string() : trim(text.substr(eq + 1));
  if (key.empty() || value.empty())
    throw CaseError(shown + ": expected section.key=value, e.g. physics.xi=0.5");

  std::vector<std::string> parts;
  for (std::size_t start = 0;;) {
    const auto dot = key.find('.', start);
    parts.push_back(key.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  for (const auto& part : parts) {
    if (part.empty() || part.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-") != std::string::npos)
      throw CaseError(shown + ": key " + fmt_string_short(key) +
                      " must be dotted names of letters, digits, _ and -");
  }
  if (parts.size() < 2)
    throw CaseError(shown + ": key \"" + key + "\" must name a section and a key, e.g. physics.xi");
  const int depth = static_cast<int>(parts.size());
  if (depth > kMaxCaseNesting)
    throw CaseError(shown + ": key nests " + std::to_string(depth) + " tables deep; at most " +
                    std::to_string(kMaxCaseNesting) + " levels are allowed");

  // The value as TOML; a bare word that is not TOML (spm, wendland2) is a string.
  const std::string document = "v = " + value;
  if (line_exceeding_nesting(document, depth - 1, kMaxCaseNesting) != 0)
    throw CaseError(shown + ": the value nests deeper than " + std::to_string(kMaxCaseNesting) +
                    " levels (arrays, inline tables)");
  toml::table parsed;
  try {
    parsed = toml::parse(document, std::string_view("--set"));
  } catch (const toml::parse_error&) {
    if (value.find_first_of("\"'[]{}=#\n") != std::string::npos)
      throw CaseError(shown + ": value " + clip(value) + " is not a valid TOML value");
    // The resolved case writes the word back as a TOML string, which must read back.
    if (!plain_text(value))
      throw CaseError(shown + ": value " + clip(value) +
                      " is neither TOML nor plain text (control characters or invalid UTF-8)");
    parsed.insert_or_assign("v", value);
  }
  // "1\nother = 2" parses, but is not one value.
  if (parsed.size() != 1 || !parsed.get("v"))
    throw CaseError(shown + ": value " + clip(value) + " is not a single TOML value");

  toml::table* table = &root;
  std::string path;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    path += (i ? "." : "") + parts[i];
    toml::node* next = table->get(parts[i]);
    if (!next) {
      table->insert_or_assign(parts[i], toml::table{});
      next = table->get(parts[i]);
      ctx.overridden.emplace(path, text);
    }
    if (!next->is_table())
      throw CaseError(shown + ": " + path + " is not a table, so " + key + " cannot be set");
    table = next->as_table();
  }
  parsed.get("v")->visit([&](const auto& v) { table->insert_or_assign(parts.back(), v); });
  ctx.overridden.insert_or_assign(key, text);
}

}  // namespace spmode
