# The Python client package voxelizer_client: its sources copied beside stubs generated from the
# proto into ${CMAKE_BINARY_DIR}/python (PYTHONPATH=build/python), installed into dist-packages.
# The stubs' proto path is mapped to voxelizer_client/_generated, so protoc writes them inside
# the package and the gRPC module imports its messages through it: no top-level `voxelizer`
# package. Building needs protoc and grpc_python_plugin only; the tests also need Debian's
# python3-grpcio, python3-protobuf and python3-numpy.
find_package(Protobuf REQUIRED)
find_program(GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)

set(python_out ${CMAKE_BINARY_DIR}/python)
set(package_out ${python_out}/voxelizer_client)
set(proto_dir ${CMAKE_SOURCE_DIR}/proto)
set(proto_src ${proto_dir}/voxelizer/v1/voxelizer.proto)
set(stub_dir ${package_out}/_generated/voxelizer/v1)
set(stubs ${stub_dir}/voxelizer_pb2.py ${stub_dir}/voxelizer_pb2_grpc.py)
add_custom_command(
  OUTPUT ${stubs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${python_out}
  COMMAND protobuf::protoc --proto_path=voxelizer_client/_generated=${proto_dir}
          --python_out=${python_out} --grpc_python_out=${python_out}
          --plugin=protoc-gen-grpc_python=${GRPC_PYTHON_PLUGIN} ${proto_src}
  DEPENDS ${proto_src}
  COMMENT "Generating Python for voxelizer.proto")

file(GLOB package_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/voxelizer_client/*.py)
set(package_copies)
foreach(source IN LISTS package_sources)
  get_filename_component(name ${source} NAME)
  add_custom_command(
    OUTPUT ${package_out}/${name}
    COMMAND ${CMAKE_COMMAND} -E copy ${source} ${package_out}/${name}
    DEPENDS ${source})
  list(APPEND package_copies ${package_out}/${name})
endforeach()
add_custom_target(python_client ALL DEPENDS ${stubs} ${package_copies})

# Debian's python3 searches lib/python3.X/dist-packages under both /usr and /usr/local. Building
# needs no Python (the container's build stage has none): without one, Debian's version-less
# folder, which only the /usr prefix has on its path.
find_program(SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
set(python_site lib/python3/dist-packages)
if(SYSTEM_PYTHON3)
  execute_process(
    COMMAND ${SYSTEM_PYTHON3} -c "import sys; print('%d.%d' % sys.version_info[:2])"
    OUTPUT_VARIABLE python_version OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
  set(python_site lib/python${python_version}/dist-packages)
endif()
set(VOXEL_PYTHON_INSTALL_DIR ${python_site} CACHE STRING
    "where cmake --install puts voxelizer_client, relative to the prefix")
install(DIRECTORY ${package_out} DESTINATION ${VOXEL_PYTHON_INSTALL_DIR}
        PATTERN __pycache__ EXCLUDE)

if(VOXEL_BUILD_TESTS AND NOT VOXEL_FUZZ)
  # A module of tests/python run against this build's package and programs; the live ones
  # start their own voxelizer-server on 127.0.0.1.
  function(add_python_test name module)
    add_test(NAME ${name} COMMAND ${SYSTEM_PYTHON3} -m unittest -v ${module}
             WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/tests/python)
    set_tests_properties(${name} PROPERTIES TIMEOUT 300 ENVIRONMENT
      "PYTHONPATH=${python_out};PYTHONDONTWRITEBYTECODE=1;VOXEL_SERVER=$<TARGET_FILE:voxelizer-server>;VOXEL_CLI=$<TARGET_FILE:voxelize>;VOXEL_TEST_DATA=${CMAKE_SOURCE_DIR}/tests/data")
  endfunction()
  add_python_test(PythonClientReplyDecoder test_reply_decoder)
  add_python_test(PythonClientOptions test_options)
  add_python_test(PythonClientEndToEnd test_end_to_end)
  add_python_test(PythonClientCli test_cli)
  add_python_test(PythonClientSecurity test_security)
endif()
