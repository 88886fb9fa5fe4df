# A program outside the tree, built against the installed package.
cmake_minimum_required(VERSION 3.18)
project(semm_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(semm REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE semm::semm)
