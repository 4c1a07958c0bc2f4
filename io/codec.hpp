#pragma once
// Exact byte serialisation of the run results and of the relaxed bed, for shipping them between MPI
// ranks (parallel/spread.hpp).  CBOR (nlohmann-json): every double is stored in a binary format
// that round-trips bit for bit, so a result rebuilt on rank 0 is the result computed on its rank.
#include <string>

#include "granular/state.hpp"
#include "io/results.hpp"

namespace molesim::io::codec {

std::string encode(const ImpactResult& r);
ImpactResult decode_impact(const std::string& bytes);
std::string encode(const HammerResult& r);
HammerResult decode_hammer(const std::string& bytes);
std::string encode(const granular::BedState& bed, const BedInfo& info);
void decode(const std::string& bytes, granular::BedState& bed, BedInfo& info);

}  // namespace molesim::io::codec
