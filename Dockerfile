# voxelizer: the gRPC server, the voxelize client and voxelize-load in one image.
#   podman build -t voxelizer .        (or docker build)
#   podman run -p 50051:50051 voxelizer
# Flags come from VOXELIZER_<FLAG> environment variables (see voxelizer-server --help).
# On a GPU node the NVIDIA container runtime injects its EGL driver (NVIDIA_DRIVER_CAPABILITIES
# below asks for graphics); without a GPU, Mesa's llvmpipe and the CPU backend serve.

FROM debian:bookworm AS builder
COPY scripts/install-deps.sh /src/scripts/install-deps.sh
RUN bash /src/scripts/install-deps.sh --build-only && rm -rf /var/lib/apt/lists/*
# Only what the build reads, so that changes to docs/, deploy/ or tests/ keep this layer cached.
COPY CMakeLists.txt /src/
COPY proto /src/proto
COPY common /src/common
COPY io /src/io
COPY rpc /src/rpc
COPY gpu /src/gpu
COPY client /src/client
COPY server /src/server
COPY bench /src/bench
COPY python /src/python
COPY data /src/data
COPY scripts /src/scripts
WORKDIR /src
RUN rm -rf build && CCACHE_DISABLE=1 CMAKE_ARGS=-DVOXEL_BUILD_TESTS=OFF \
    TARGETS="voxelizer-server voxelize voxelize-load" bash scripts/build.sh \
 && install -d /out/bin /out/share/voxelizer \
 && install -s build/server/voxelizer-server build/client/voxelize build/client/voxelize-load /out/bin/ \
 && cp data/spot.obj data/README.md /out/share/voxelizer/

FROM debian:bookworm-slim
# Runtime libraries only: gRPC, protobuf, OpenSSL (the key-pair check), Draco, Assimp, libpng,
# OpenVDB and libzip (.vdb, .npz), ISA-L (the crc32), spdlog; GLVND's EGL with Mesa's EGL and
# llvmpipe as the fallback device.
RUN apt-get update && apt-get install -y --no-install-recommends \
      libgrpc++1.51 libprotobuf32 libssl3 libdraco7 libassimp5 libpng16-16 libspdlog1.10 libfmt9 \
      libopenvdb10.0 libzip4 libisal2 \
      libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 \
      libegl1 libopengl0 libegl-mesa0 libgl1-mesa-dri \
 && rm -rf /var/lib/apt/lists/*
COPY --from=builder /out/bin/ /usr/local/bin/
COPY --from=builder /out/share/voxelizer/ /usr/local/share/voxelizer/
ENV NVIDIA_VISIBLE_DEVICES=all \
    NVIDIA_DRIVER_CAPABILITIES=compute,graphics,utility \
    VOXELIZER_LISTEN=0.0.0.0:50051
RUN useradd --system --uid 10001 --no-create-home --shell /usr/sbin/nologin voxelizer
USER 10001
EXPOSE 50051
# The port the server listens on, whatever VOXELIZER_LISTEN says (0.0.0.0:P -> 127.0.0.1:P).
HEALTHCHECK --interval=10s --timeout=5s --start-period=10s --retries=3 \
  CMD ["sh", "-c", "exec voxelize --health \"127.0.0.1:${VOXELIZER_LISTEN##*:}\" --deadline 4s"]
ENTRYPOINT ["voxelizer-server"]
