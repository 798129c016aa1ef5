#pragma once

#include <optional>
#include <vector>

#include "legofn/mapping/keyframes.hpp"

namespace legofn {

/// Loop candidate search as LeGO-LOAM does it (stage 8): among keyframes older than
/// time_gap_s (so the recent, trivially overlapping ones never count), the one nearest to the
/// query's estimated position, if within search_radius_m. Returns its keyframe index.
///
/// A linear pass over the keyframe positions: a few thousand distance tests cost microseconds,
/// less than rebuilding a KD-tree of positions every keyframe.
std::optional<int> find_loop_candidate(const std::vector<Keyframe>& keyframes, int query,
                                       double search_radius_m, double time_gap_s);

}  // namespace legofn
