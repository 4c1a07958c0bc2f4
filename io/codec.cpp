#include "io/codec.hpp"

#include <nlohmann/json.hpp>

// Every member must be listed: a member left out would silently be lost between ranks and the MPI run
// would differ from the serial one.  The size checks make a new member a compile error here.
static_assert(sizeof(molesim::io::ImpactResult) == 376 && sizeof(molesim::io::Snapshot) == 224,
              "ImpactResult/Snapshot changed: list the new member in io/codec.cpp, then update this size");
static_assert(sizeof(molesim::io::HammerResult) == 528 && sizeof(molesim::io::StrokeRecord) == 152,
              "HammerResult/StrokeRecord changed: list the new member in io/codec.cpp, then update this size");
static_assert(sizeof(molesim::granular::BedState) == 248 && sizeof(molesim::io::BedInfo) == 120 &&
                  sizeof(molesim::granular::RelaxReport) == 40,
              "BedState/BedInfo/RelaxReport changed: list the new member in io/codec.cpp, then update this size");

namespace molesim::granular {
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(Vec2, x, y)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(RelaxReport, converged, time, kinetic_per_disc, threshold, steps)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(BedState, n, n_bodies, t, q, r, m, inv_m, inv_I, wall_preload, id, species,
                                   body_force_ext, surface_y)
}  // namespace molesim::granular

namespace molesim::io {
using namespace molesim::scenarios;
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(Snapshot, t, x, y, r, vx, vy, force, id, outline_x, outline_y)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ImpactResult, name, angle_deg, tip_length, surface_y, t, depth, velocity, force,
                                   tip_depth, probe_depth, probe_vy, final_depth, max_depth, stop_time, stopped,
                                   passed_through, settled, settle_time, incomplete, steps, wall_s, particles, bottom, snapshots)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(StrokeRecord, index, depth, progress, recoil, v_peak, duration, at_rest, released,
                                   d_kinetic, d_brake, damper, impacts, work_gravity, work_bed, work_bed_bedside,
                                   closure, closure_J, max_overlap_fraction, work_tether_drag)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(HammerResult, name, angle_deg, initial_depth, final_depth, mean_progress,
                                   slice_fraction, settled, settle_time, particles, steps, wall_s, strokes, incomplete, t, z_h, z_c, z_s, v_h, v_c, v_s,
                                   a_h, a_c, a_s, f_bed, f_drive, f_brake, stroke, snapshots)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(BedInfo, cache_file, bed_file, from_cache, relax, build_wall_s)
}  // namespace molesim::io

namespace molesim::io::codec {

namespace {
std::string to_bytes(const nlohmann::json& j) {
  std::string s;
  nlohmann::json::to_cbor(j, s);
  return s;
}
}  // namespace

std::string encode(const ImpactResult& r) { return to_bytes(r); }
ImpactResult decode_impact(const std::string& bytes) { return nlohmann::json::from_cbor(bytes).get<ImpactResult>(); }
std::string encode(const HammerResult& r) { return to_bytes(r); }
HammerResult decode_hammer(const std::string& bytes) { return nlohmann::json::from_cbor(bytes).get<HammerResult>(); }

std::string encode(const granular::BedState& bed, const BedInfo& info) {
  return to_bytes(nlohmann::json{{"bed", bed}, {"info", info}});
}

void decode(const std::string& bytes, granular::BedState& bed, BedInfo& info) {
  const nlohmann::json j = nlohmann::json::from_cbor(bytes);
  j.at("bed").get_to(bed);
  j.at("info").get_to(info);
}

}  // namespace molesim::io::codec
