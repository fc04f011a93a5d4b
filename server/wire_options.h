// The request's options message copied field by field into RequestOptions, judging nothing
// (request_validation.h decides). Its own file so that the fuzzer drives the same copy the call
// reactor makes.
#pragma once

#include "server/request_validation.h"
#include "voxelizer/v1/voxelizer.pb.h"

namespace voxel::server {

RequestOptions FromWireOptions(const voxelizer::v1::VoxelizeOptions& in);

}  // namespace voxel::server
