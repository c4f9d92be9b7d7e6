#pragma once
// Progressive 2D sample patterns on the unit square. Point i of a pattern is light i, so every
// pattern is progressive: the first n points of N are the points of n.
//
// Best prefix lengths (where the prefix is best stratified):
//  - Halton(2,3): N = 2^a 3^b (8, 24, 72, 216, 648, ...; the paper's 72 and 216);
//  - relaxed Halton: the layer boundaries 8 * 3^k (8, 24, 72, 216, 648, 1944), where each block
//    was relaxed with all earlier points fixed; any N is blue-noise-like, these are best
//    (measured minimum distance 0.62-0.72 / sqrt(N) at 24..1944, 1.7-2.2x Halton's from 72 on;
//    0.47-0.57 / sqrt(N) inside a block, where part of it is revealed);
//  - Owen-scrambled Sobol: powers of two, best at powers of four (elementary intervals of the
//    (0,2)-sequence are square there).
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include <glm/vec2.hpp>

#include "ls/core/names.h"

namespace ls {

enum class Pattern {
  Halton,         ///< Halton(2,3), exact radical inverses
  HaltonRelaxed,  ///< Halton(2,3) relaxed by Lloyd's method block by block (blue noise)
  Sobol,          ///< Owen-scrambled Sobol (0,2)-sequence, fixed seed
};

/// halton, halton-relaxed, sobol (names.h).
NameTable<Pattern> patternNames();
std::string_view patternName(Pattern p);
std::optional<Pattern> parsePattern(std::string_view name);

/// Radical inverse of index in base 2 or 3 (or any base >= 2), exact (correctly rounded to
/// double) for every 64-bit index, except that a value that would round up to 1 is returned as
/// the largest double below 1, so the result is always in [0,1). Base 0 or 1 gives 0.
/// Exact for index < 2^32 in base 2 (a dyadic fraction of at most 32 bits).
double radicalInverse(unsigned base, std::uint64_t index);

/// Point i of Halton(2,3).
glm::dvec2 halton(std::uint64_t index);

/// Point i of the Owen-scrambled Sobol (0,2)-sequence with the given seed: 64-bit digits, each
/// dimension scrambled by Owen's nested uniform scramble driven by a hash keyed by (seed,
/// dimension), exact to 36 digits (to all 64 for i < 2^36), then rounded down to 53 bits.
/// Any 2^m consecutive points starting at a multiple of 2^m form a (0,m,2)-net.
glm::dvec2 sobolOwen(std::uint64_t index, std::uint32_t seed = 0x6c737472u);

/// The first n points of a pattern, each in [0,1)^2. The relaxed pattern is computed once per
/// process and cached (thread-safe, deterministic); points past the largest relaxed block are
/// plain Halton points.
std::vector<glm::dvec2> generatePattern(Pattern p, std::size_t n);

/// The largest n for which HaltonRelaxed is relaxed; later points are plain Halton.
std::size_t relaxedPatternLimit();

/// Computes the relaxed Halton table (the first relaxedPatternLimit() points of HaltonRelaxed)
/// from scratch, uncached; generatePattern serves a cached copy. For benchmarks and tests.
std::vector<glm::dvec2> computeRelaxedHalton();

}  // namespace ls
