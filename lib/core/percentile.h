// One percentile of a sample, the nearest-rank way (krc4-sim's answer times, timecodelatency's
// glass-to-glass latency).
#pragma once

#include <vector>

namespace sg {

// p in 0..100 of an unsorted sample (copy sorted inside); NaN for an empty sample.
double Percentile(std::vector<double> v, double p);

}  // namespace sg
