#pragma once
// Contact history of the Spring law (granular/contact_law.hpp): the tangential spring xi of every pair
// contact lives beside its neighbour-list entry (ForceWork::pair_xi) while a Simulation runs, so the hot
// loop reads and writes it in entry order.  The list is rebuilt every few steps and the discs are
// re-ordered at each build, so the springs are carried from the old list to the new one by disc id
// (BedState::id survives the re-ordering).  Between Simulations (relaxation, bed cache, impact) the
// springs travel with the BedState, keyed by id (BedState::spring_*).  Wall and body springs are
// stored by disc id from the start and need no carrying.
#include <cstdint>
#include <vector>

#include "granular/forces.hpp"
#include "granular/neighbor.hpp"
#include "granular/state.hpp"

namespace molesim::granular {

// Pair springs in CSR form over one ordering of the discs: the springs of disc o are
// (partner[k], xi[k]) for start[o] <= k < start[o + 1].
struct SpringTable {
  std::vector<std::uint32_t> start, partner;
  std::vector<double> xi;
};

// 1 + the largest disc id (the size of id-keyed arrays).
std::size_t id_count(const BedState& s);

// xi of every entry of nl (its current disc order) looked up in src, where src_of[i] is the index in
// src's ordering of the disc now at i (UINT32_MAX: none); a pair is found under either of its discs
// (a half list may store it under the other one after a rebuild).  Entries not found get 0.
void carry_pair_springs(const SpringTable& src, const std::vector<std::uint32_t>& src_of,
                        const NeighborList& nl, std::vector<double>& xi, int threads);

// The running springs (nl order, w) into the state's id-keyed record, and back after a rebuild.
void store_springs(const NeighborList& nl, const ForceWork& w, BedState& s);
void load_springs(const BedState& s, const NeighborList& nl, ForceWork& w, int threads);

// Make the id-keyed wall and body springs of w fit ids < id_count(s) and n_bodies bodies (kept values
// stay), and pair_xi the entry count of nl (zeros if it does not fit: a list the carry has not seen).
void size_springs(const BedState& s, const NeighborList& nl, std::size_t n_bodies, ForceWork& w);

}  // namespace molesim::granular
