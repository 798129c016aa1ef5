#pragma once

#include "legofn/registration/prepared_cloud.hpp"
#include "legofn/registration/result.hpp"

// One function per method, called by align() (which validates, prepares and scores the result).
// They fill T_target_source, converged, iterations and information.
namespace legofn::registration::detail {

RegistrationResult align_icp(const PreparedCloud& source, const PreparedCloud& target,
                             const RegistrationOptions& options);
RegistrationResult align_plane_icp(const PreparedCloud& source, const PreparedCloud& target,
                                   const RegistrationOptions& options);
RegistrationResult align_gicp(const PreparedCloud& source, const PreparedCloud& target,
                              const RegistrationOptions& options);
/// refine: after the filtered iterations converge, iterate on every association (standalone
/// faster_gicp); fn skips it because NDT refines the result.
RegistrationResult align_faster_gicp(const PreparedCloud& source, const PreparedCloud& target,
                                     const RegistrationOptions& options, bool refine);
RegistrationResult align_ndt(const PreparedCloud& source, const PreparedCloud& target,
                             const RegistrationOptions& options);

}  // namespace legofn::registration::detail
