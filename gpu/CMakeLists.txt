# Mesh preparation (weld, groups) alone, without GL: the client checks upload encodings with it.
add_library(voxel_mesh_prep STATIC mesh_prep.cc)
target_link_libraries(voxel_mesh_prep PUBLIC voxel_common)

# The engine: pass planning, CPU and GL slice backends, the vote (and mesh preparation).
add_library(voxel_engine STATIC
  backend_factory.cc
  context_pool.cc
  cpu_slice_backend.cc
  cpu_surface.cc
  egl_context.cc
  egl_display.cc
  gl_objects.cc
  gl_slice_backend.cc
  grid_space.cc
  option_names.cc
  pass_plan.cc
  triangle_box.cc
  vote.cc
  voxelizer.cc
)
target_link_libraries(voxel_engine PUBLIC voxel_mesh_prep voxel_common Threads::Threads OpenGL::EGL
                      OpenGL::OpenGL)
