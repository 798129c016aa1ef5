#pragma once

#include <string>

#include "legofn/core/types.hpp"
#include "legofn/registration/prepared_cloud.hpp"
#include "legofn/registration/result.hpp"

namespace legofn::registration {

/// The registration methods; all return the same RegistrationResult.
enum class Method {
  kIcp,         ///< point-to-point ICP (LeGO-LOAM's loop registration)
  kPlaneIcp,    ///< point-to-plane ICP, target normals from the covariances
  kGicp,        ///< generalized ICP (Segal et al. 2009)
  kFasterGicp,  ///< GICP with the paper's two acceptance-rejection filters (eq. 1-5)
  kNdt,         ///< NDT, Newton's method on Magnusson's score (eq. 6-9)
  kFn,          ///< faster_gicp, then ndt from its result (the paper's loop registration),
                ///< then a GICP polish unless options.fn.gicp_polish is false (FnOptions)
};

/// "icp", "plane_icp", "gicp", "faster_gicp", "ndt" or "fn"; throws InvalidInput otherwise.
Method method_from_string(const std::string& name);
std::string to_string(Method method);

/// Registers source onto target: result.T_target_source maps source points into the target frame.
/// Both clouds are downsampled with options.downsampling_resolution_m first. Throws InvalidInput
/// for clouds with fewer than 10 finite points, non-finite values or invalid options.
/// result.information is the last Gauss-Newton Hessian (sum of J^T M J) for the ICP/GICP family
/// and the Hessian of the NDT score for ndt and fn: comparable within a method, not across them.
/// Deterministic: the same input, options and seed give bit-identical results for any
/// num_threads.
RegistrationResult align(const PointCloud& source, const PointCloud& target, Method method,
                         const RegistrationOptions& options);

/// The same on clouds prepared once (KD-tree, covariances), e.g. a loop target tried against
/// several sources. The downsampling of options is ignored: the prepared clouds already are.
RegistrationResult align(const PreparedCloud& source, const PreparedCloud& target, Method method,
                         const RegistrationOptions& options);

}  // namespace legofn::registration
