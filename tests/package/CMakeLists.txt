# An outside project built against an installed wvol (tests/package_test.sh).
cmake_minimum_required(VERSION 3.20)
project(wvol_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(wvol 0.1 REQUIRED COMPONENTS codec formats render)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE wvol::codec wvol::formats wvol::render)
