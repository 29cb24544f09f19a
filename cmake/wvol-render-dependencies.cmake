# What wvol::render links: tinyxml2 (3D Slicer presets) and nlohmann_json (ParaView presets).
include(CMakeFindDependencyMacro)
find_dependency(PkgConfig)
find_dependency(nlohmann_json)
if(NOT TARGET PkgConfig::TINYXML2)
  pkg_check_modules(TINYXML2 REQUIRED QUIET IMPORTED_TARGET tinyxml2)
endif()
