#pragma once
// The list of SPH kernels. Everything that enumerates kernels follows from it: the
// KernelKind enum (in this order), the case-file names (kernel_name, kernel_from_name,
// kernel_names), the run-time dispatch with_kernel (kernels.hpp) and the explicit
// instantiations of the SPM scheme, one translation unit per kernel, which CMakeLists.txt
// generates from the X(name) lines below (keep one entry per line, in that form).
//
// Adding a kernel: its shape detail::Shape<KernelKind::name, D> for D = 1, 2, 3 in
// kernel_shapes.hpp, one line X(name) here, and its reference form in tests/test_kernels.cpp.
#include <array>
#include <span>
#include <string_view>

// clang-format off
#define SPMODE_KERNEL_LIST(X) \
  X(cubic)                    \
  X(quintic)                  \
  X(gaussian)                 \
  X(wendland2)                \
  X(wendland4)
// clang-format on

namespace spmode {

#define SPMODE_KERNEL_ENUMERATOR(name) name,
enum class KernelKind { SPMODE_KERNEL_LIST(SPMODE_KERNEL_ENUMERATOR) };
#undef SPMODE_KERNEL_ENUMERATOR

namespace detail {
#define SPMODE_KERNEL_KIND(name) KernelKind::name,
inline constexpr std::array kKernelKinds{SPMODE_KERNEL_LIST(SPMODE_KERNEL_KIND)};
#undef SPMODE_KERNEL_KIND

#define SPMODE_KERNEL_NAME(name) std::string_view(#name),
inline constexpr std::array kKernelNames{SPMODE_KERNEL_LIST(SPMODE_KERNEL_NAME)};
#undef SPMODE_KERNEL_NAME

static_assert(kKernelNames.size() == kKernelKinds.size());
}  // namespace detail

// Every kernel kind and its case-file name, in list order (kernel_names()[i] names
// kernel_kinds()[i]).
constexpr std::span<const KernelKind> kernel_kinds() { return detail::kKernelKinds; }
constexpr std::span<const std::string_view> kernel_names() { return detail::kKernelNames; }

}  // namespace spmode
