#pragma once
// The OctoMap comparator of `bench octree` (bench/OctreeComparator.h), in the OctoMap
// library of its own (tessera_bench_octomap) so that only `tessera-bench-octomap` links
// OctoMap.
//
// Each frame: the pixels the inserter (wavelet/DepthFrameOctreeInserter.h) makes rays of
// (every pixel_stride-th in u and v, finite positive depth, range along the ray at least
// min_range_m) back-projected to their points in the world frame with the same
// T_world_camera, then octomap::OcTree::insertPointCloud from the camera centre at the
// octree's voxel size. A ray at or beyond max_range_m is dropped as the inserter drops it
// (NoReturnPolicy::kDiscard), or with kNoImpact kept and cut by insertPointCloud's
// max_range, free up to it with no hit, as the inserter's no-impact ray. Timed: the
// back-projection and insertPointCloud (the inserter's timed insert also starts from the
// depth image). Model: prob_hit and prob_miss are the inserter's l_occ and l_free as
// probabilities (its p_occ and p_free for the prior 0.5), the clamping thresholds the
// octree's clamp_log_odds. OctoMap has one hit and one miss value: the Gaussian rise of
// the inserter's Gaussian kinds before the hit has no counterpart.
//
// compare(): over every voxel Tessera's octree has observed, OctoMap's search at the
// voxel's centre (both lattices have voxel x over [x, x+1) times the voxel edge); over
// every voxel of OctoMap's leaves, Tessera's voxel(). No sampling: every voxel of both.
// Figures: bytes (OcTree::memoryUsage()), nodes (OcTree::size()), class_agreement (the
// share of the voxels both observed whose classes, log-odds > 0 or not, agree),
// both_observed, observed_only_tessera, observed_only_octomap.
#include <memory>
#include <vector>

#include "bench/OctreeComparator.h"

namespace tessera {

std::unique_ptr<OctreeComparator> MakeOctomapOctreeComparator();

// One frame's points in the world frame as the comparator hands them to insertPointCloud
// (the camera centre is T_world_camera.translation_m), in the inserter's pixel order.
std::vector<Eigen::Vector3d> DepthFrameWorldPoints(const DepthCamera& camera, const DepthFrameInsertOptions& insert,
                                                   const DepthImage& depth, const Transform3& T_world_camera);

}  // namespace tessera
