// The nesting scan of a case's text (case_reader.hpp).
#include <vector>

#include "io/case_reader.hpp"

namespace spmode {

// The 1-based line where `text` (TOML) first nests deeper than `limit`, or 0. Depth counts
// the tables, arrays and inline tables around a value, from `base` for the document's
// root: [a.b] is a table at depth 2, a key x in it and `a.b.x = 1` are at depth 3, the
// entries of x = [[1]] at 4 and 5. It reads the text's structure only (strings, comments,
// headers, keys, brackets), in one pass and without recursion, so it runs before the
// parser: toml++ 3.3 builds dotted keys and headers of any depth and then walks the tree
// recursively (update_region_ends() overflowed the stack at 500 000 levels, which fit in a
// 1 MiB file), and so did our repr() for a message at 20 000 levels. Input that is not
// TOML can be miscounted; the parser then rejects it before it reads past that place.
int line_exceeding_nesting(std::string_view text, int base, int limit) {
  const std::size_t n = text.size();
  std::size_t i = 0;
  int line = 1;
  enum class Mode { statement, key, value } mode = Mode::statement;
  int table_depth = base;  // depth of the table the last [header] opened
  int depth = base;        // key: the depth of the key read; value: of the value to read
  struct Open {
    char bracket;  // '[' or '{'
    int depth;     // depth of the array or inline table
  };
  std::vector<Open> open;

  // Steps over the string at text[i]: "...", '...', """...""" or '''...'''.
  const auto skip_string = [&] {
    const char q = text[i];
    const std::string_view triple = q == '"' ? "\"\"\"" : "'''";
    const bool multi = text.substr(i, 3) == triple;
    i += multi ? 3 : 1;
    while (i < n) {
      const char c = text[i];
      if (c == '\n') {
        if (!multi) return;  // unterminated: the parser stops here
        ++line;
      } else if (c == '\\' && q == '"') {
        if (i + 1 < n && text[i + 1] == '\n') ++line;
        ++i;
      } else if (c == q && !multi) {
        ++i;
        return;
      } else if (c == q && text.substr(i, 3) == triple) {
        i += 3;
        for (int extra = 0; extra < 2 && i < n && text[i] == q; ++extra) ++i;  // """a"""""
        return;
      }
      ++i;
    }
  };

  while (i < n) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      ++i;
      if (open.empty()) mode = Mode::statement;
      continue;
    }
    if (c == '#') {
      while (i < n && text[i] != '\n') ++i;
      continue;
    }
    switch (mode) {
      case Mode::statement:
        if (c == ' ' || c == '\t' || c == '\r') {
          ++i;
        } else if (c == '[') {
          // [a.b] or [[a.b]]: each dotted part a table; an array of tables adds its array.
          ++i;
          const bool array = i < n && text[i] == '[';
          int parts = 1;
          while (i < n && text[i] != ']' && text[i] != '\n') {
            if (text[i] == '"' || text[i] == '\'') {
              skip_string();
            } else {
              parts += text[i] == '.';
              ++i;
            }
          }
          table_depth = base + parts + (array ? 1 : 0);
          if (table_depth > limit) return line;
          mode = Mode::value;  // the rest of the line: the parser allows only a comment
          depth = table_depth;
          if (i < n && text[i] == ']') ++i;
          if (array && i < n && text[i] == ']') ++i;
        } else {
          mode = Mode::key;
          depth = table_depth + 1;
          if (depth > limit) return line;
        }
        break;
      case Mode::key:
        if (c == '"' || c == '\'') {
          skip_string();
          break;
        }
        if (c == '.' && ++depth > limit) return line;
        if (c == '=') mode = Mode::value;
        if (c == '}' && !open.empty()) {  // {} or a trailing comma
          depth = open.back().depth;
          open.pop_back();
          mode = Mode::value;
        }
        ++i;
        break;
      case Mode::value:
        if (c == '"' || c == '\'') {
          skip_string();
          break;
        }
        if (c == '[' || c == '{') {
          open.push_back({c, depth});
          if (++depth > limit) return line;
          if (c == '{') mode = Mode::key;
        } else if ((c == ']' || c == '}') && !open.empty()) {
          depth = open.back().depth;
          open.pop_back();
        } else if (c == ',' && !open.empty()) {
          depth = open.back().depth + 1;
          if (open.back().bracket == '{') mode = Mode::key;
        }
        ++i;
        break;
    }
  }
  return 0;
}

}  // namespace spmode
