# Mesh preparation (weld, groups) alone, without GL: the client checks upload encodings with it.
add_library(voxel_mesh_prep STATIC mesh_prep.cc parallel_for.cc)
target_link_libraries(voxel_mesh_prep PUBLIC voxel_common Threads::Threads)

# The engine: what both backends share here (pass planning, grid space, the vote, the context
# pool, backend choice), the CPU backend in cpu/ and the EGL/OpenGL backend in gl/.
add_library(voxel_engine STATIC
  backend_factory.cc
  context_pool.cc
  grid_space.cc
  host_winding.cc
  option_names.cc
  pass_plan.cc
  vote.cc
  voxelizer.cc
  job_memory.cc
  cpu/column_raster.cc
  cpu/cpu_slice_backend.cc
  cpu/cpu_surface.cc
  cpu/crossing_sweep.cc
  cpu/triangle_box.cc
  gl/egl_context.cc
  gl/egl_display.cc
  gl/gl_objects.cc
  gl/gl_device_vote.cc
  gl/gl_slice_backend.cc
)
target_link_libraries(voxel_engine PUBLIC voxel_winding voxel_mesh_prep voxel_common Threads::Threads OpenGL::EGL
                      OpenGL::OpenGL)

# Generalized winding numbers (Barill et al.'s fast evaluator and the exact sum) and the winding
# vote's refinement of leaking columns; CPU only.
add_library(voxel_winding STATIC winding/fast_winding_number.cc winding/winding_refiner.cc)
target_link_libraries(voxel_winding PUBLIC voxel_mesh_prep voxel_common Threads::Threads)
