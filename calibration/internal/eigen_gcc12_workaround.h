// GCC 12 reports false "(may be) used uninitialized" and "array subscript outside bounds"
// warnings inside its own AVX-512 intrinsics when Eigen's dynamic-size products are inlined
// with -march=native (GCC bugs 105593, 106247; fixed in GCC 13; the sanitizer build reports
// the first as -Wuninitialized). Include this first in a source file that multiplies dynamic
// Eigen matrices; it silences them for that file only.
#pragma once

#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Warray-bounds"
