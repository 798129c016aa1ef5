// Times PCL's NDT and GICP on one pair for benchmarks/registration.py, from raw clouds:
//   pcl_bench <ndt|gicp> source.f32 target.f32 init.txt voxel_m ndt_resolution_m max_corr_m
// Clouds are float32 x,y,z triples; init.txt holds 16 numbers (row-major T_target_source guess).
// Prints one line: milliseconds (downsampling included), converged, then the 16 numbers of the
// result. Timing covers the same work as legofn.registration.align: downsample both clouds,
// build the target structures, register.
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/ndt.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

namespace {

Cloud::Ptr read_cloud(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  const std::streamsize bytes = in.tellg();
  in.seekg(0);
  std::vector<float> xyz(static_cast<std::size_t>(bytes) / sizeof(float));
  in.read(reinterpret_cast<char*>(xyz.data()), bytes);
  Cloud::Ptr cloud(new Cloud);
  for (std::size_t i = 0; i + 2 < xyz.size(); i += 3)
    cloud->push_back(pcl::PointXYZ(xyz[i], xyz[i + 1], xyz[i + 2]));
  return cloud;
}

Cloud::Ptr downsample(const Cloud::Ptr& cloud, float voxel_m) {
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setLeafSize(voxel_m, voxel_m, voxel_m);
  grid.setInputCloud(cloud);
  Cloud::Ptr out(new Cloud);
  grid.filter(*out);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 8) {
    std::cerr << "usage: pcl_bench <ndt|gicp> source target init voxel_m ndt_res_m max_corr_m\n";
    return 2;
  }
  const std::string method = argv[1];
  const Cloud::Ptr source_raw = read_cloud(argv[2]);
  const Cloud::Ptr target_raw = read_cloud(argv[3]);
  Eigen::Matrix4f init;
  std::ifstream init_file(argv[4]);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) init_file >> init(r, c);
  const float voxel_m = std::stof(argv[5]);
  const float ndt_resolution_m = std::stof(argv[6]);
  const float max_corr_m = std::stof(argv[7]);

  const auto start = std::chrono::steady_clock::now();
  const Cloud::Ptr source = downsample(source_raw, voxel_m);
  const Cloud::Ptr target = downsample(target_raw, voxel_m);
  Cloud aligned;
  Eigen::Matrix4f result;
  bool converged = false;
  if (method == "ndt") {
    pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ> ndt;
    ndt.setResolution(ndt_resolution_m);
    ndt.setStepSize(0.1);
    ndt.setTransformationEpsilon(1e-4);
    ndt.setMaximumIterations(64);
    ndt.setInputSource(source);
    ndt.setInputTarget(target);
    ndt.align(aligned, init);
    result = ndt.getFinalTransformation();
    converged = ndt.hasConverged();
  } else {
    pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
    gicp.setMaxCorrespondenceDistance(max_corr_m);
    gicp.setTransformationEpsilon(1e-4);
    gicp.setMaximumIterations(64);
    gicp.setInputSource(source);
    gicp.setInputTarget(target);
    gicp.align(aligned, init);
    result = gicp.getFinalTransformation();
    converged = gicp.hasConverged();
  }
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::printf("%.3f %d", ms, converged ? 1 : 0);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) std::printf(" %.9g", result(r, c));
  std::printf("\n");
  return 0;
}
