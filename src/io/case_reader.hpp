#pragma once
// The steps of reading a case before its keys (case.cpp): the nesting scan that runs
// before the TOML parser, and the --set overrides merged into the parsed document.
#include <string>
#include <string_view>

#include <toml++/toml.h>

#include "io/case_section.hpp"

namespace spmode {

// The 1-based line where `text` (TOML) first nests deeper than `limit`, or 0 (depth counted
// from `base` for the document's root).
int line_exceeding_nesting(std::string_view text, int base, int limit);

// Merges one "section.key=value" override into `root`, recording in `ctx` which paths it
// set or created (so that messages name the override as the source).
void apply_override(toml::table& root, const std::string& text, Context& ctx);

}  // namespace spmode
