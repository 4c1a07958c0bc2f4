#pragma once
// The native DEM (granular::Simulation) behind the coupling's bed interface (bed.hpp).
#include "coupling/bed.hpp"
#include "granular/simulation.hpp"

namespace molesim::coupling {

class NativeBed final : public Bed {
 public:
  explicit NativeBed(granular::Simulation& sim) : sim_(sim) {}
  double dt() const override { return sim_.dt(); }
  double time() const override { return sim_.state().t; }
  BodyPose pose(std::size_t body) const override;
  void set_pose(std::size_t body, const BodyPose& p) override;
  void step() override { sim_.step(); }
  BodyLoad load(std::size_t body) const override;
  double grain_kinetic_energy() const override { return sim_.kinetic_energy(); }
  void set_velocity_damping(double gamma) override { sim_.set_velocity_damping(gamma); }
  bool set_velocity_quench(bool on) override { sim_.set_velocity_quench(on); return true; }
  BedFrame frame(std::size_t body) const override;
  granular::StageTimes stage_times() const override { return sim_.forces().times; }

 private:
  granular::Simulation& sim_;
};

}  // namespace molesim::coupling
