#pragma once
// The magnetic field of the world: the earth field plus point dipoles (manholes, disturbed
// areas, vehicles). B = mu0/(4 pi) (3 (m.r^) r^ - m) / |r|^3, m in A·m², B in gauss.
#include <vector>

#include "server/drivers/sim/scenario.h"

namespace magnav::sim {

inline constexpr double kMu0Over4Pi = 1e-7;       // T·m/A
inline constexpr double kGaussPerTesla = 1e4;

// Field [G] at offset r_m (from the dipole to the point) of a dipole with moment m_am2.
Vec3 dipole_field_gauss(const Vec3& moment_am2, const Vec3& r_m);

// Static dipoles in a uniform grid; each dipole is stored in every cell within its cutoff
// radius, the distance beyond which its field is below cutoff_gauss.
class DipoleField {
 public:
  DipoleField() = default;
  DipoleField(std::vector<Dipole> dipoles, double cutoff_gauss = 1e-5, double cell_m = 2.0);
  Vec3 field_gauss(const Vec3& p) const;  // sum of dipoles (no earth field)
  std::size_t size() const { return dipoles_.size(); }

 private:
  std::vector<Dipole> dipoles_;
  std::vector<Dipole> far_;  // very strong dipoles, evaluated everywhere
  double cell_ = 2.0;
  double x0_ = 0, y0_ = 0;
  int nx_ = 0, ny_ = 0;
  std::vector<std::uint32_t> start_;  // nx*ny+1 offsets into items_
  std::vector<std::uint32_t> items_;
};

}  // namespace magnav::sim
