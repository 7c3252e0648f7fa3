// The doctest runner for the whole suite; each tests/test_*.cpp holds one room's tests.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>
