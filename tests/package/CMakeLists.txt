# A tiny consumer project: builds against an installed afford with
# find_package(afford CONFIG REQUIRED). Run by .ci/run after `cmake --install`.
cmake_minimum_required(VERSION 3.21)
project(afford_consumer LANGUAGES CXX)
find_package(afford 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE afford::afford)
