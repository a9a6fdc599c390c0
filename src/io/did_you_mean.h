#pragma once
// "Did you mean ...?" suggestions for mistyped keys and column names.
#include <string>
#include <string_view>
#include <vector>

namespace cotrans::io {

/// Levenshtein distance (insertions, deletions, substitutions; case-sensitive).
int edit_distance(std::string_view a, std::string_view b);

/// The candidate closest to `word` by edit distance, if it is close enough to be a likely
/// typo (distance <= max(2, |word| / 3)), ignoring case differences; empty otherwise.
std::string closest_match(std::string_view word, const std::vector<std::string>& candidates);

/// " (did you mean 'x'?)" or "" when there is no close candidate.
std::string did_you_mean(std::string_view word, const std::vector<std::string>& candidates);

}  // namespace cotrans::io
