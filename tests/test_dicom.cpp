// PLACEHOLDER (issue 8): being written.
#include <doctest/doctest.h>
