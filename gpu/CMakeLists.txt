# The engine: mesh preparation, pass planning, CPU and GL slice backends, the vote.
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
  mesh_prep.cc
  option_names.cc
  pass_plan.cc
  triangle_box.cc
  vote.cc
  voxelizer.cc
)
target_link_libraries(voxel_engine PUBLIC voxel_common Threads::Threads OpenGL::EGL OpenGL::OpenGL)
