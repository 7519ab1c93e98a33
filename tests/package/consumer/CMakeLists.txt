# A project outside talus, built against the installed package (tests/package/test_package.sh).
cmake_minimum_required(VERSION 3.25)
project(talus_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(talus 0.1 REQUIRED)

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE talus::talus)
