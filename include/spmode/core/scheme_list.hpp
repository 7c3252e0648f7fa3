#pragma once
// The list of schemes. What enumerates schemes follows from it: the Scheme enum (in this
// order), the case-file names of physics.scheme (scheme_names) and the dispatch of
// make_rhs (core/scheme.hpp).
//
// Adding a scheme `name`: its folder src/schemes/<name>/ (and include/spmode/schemes/<name>/)
// defining `std::unique_ptr<RightHandSide> make_<name>_rhs(const SchemeSetup&)`, and one
// line X(name) here (docs/architecture.md).
#include <array>
#include <span>
#include <string_view>

// clang-format off
#define SPMODE_SCHEME_LIST(X) \
  X(spm)                      \
  X(gspm)
// clang-format on

namespace spmode {

#define SPMODE_SCHEME_ENUMERATOR(name) name,
enum class Scheme { SPMODE_SCHEME_LIST(SPMODE_SCHEME_ENUMERATOR) };
#undef SPMODE_SCHEME_ENUMERATOR

namespace detail {
#define SPMODE_SCHEME_KIND(name) Scheme::name,
inline constexpr std::array kSchemes{SPMODE_SCHEME_LIST(SPMODE_SCHEME_KIND)};
#undef SPMODE_SCHEME_KIND

#define SPMODE_SCHEME_NAME(name) std::string_view(#name),
inline constexpr std::array kSchemeNames{SPMODE_SCHEME_LIST(SPMODE_SCHEME_NAME)};
#undef SPMODE_SCHEME_NAME
}  // namespace detail

// Every scheme and its case-file name, in list order (scheme_names()[i] names schemes()[i]).
constexpr std::span<const Scheme> schemes() { return detail::kSchemes; }
constexpr std::span<const std::string_view> scheme_names() { return detail::kSchemeNames; }

}  // namespace spmode
