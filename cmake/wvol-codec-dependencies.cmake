# What wvol::codec links: zstd and xxHash (and the threads library).
include(CMakeFindDependencyMacro)
find_dependency(Threads)
find_dependency(zstd)
find_dependency(PkgConfig)
if(NOT TARGET PkgConfig::XXHASH)
  pkg_check_modules(XXHASH REQUIRED QUIET IMPORTED_TARGET libxxhash)
endif()
