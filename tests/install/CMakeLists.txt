# The consumer of tests/install/consumer.cpp, built against an installed copy:
#   cmake -S tests/install -B B -DCMAKE_PREFIX_PATH=PREFIX && cmake --build B
cmake_minimum_required(VERSION 3.18)
project(intruder_consumer LANGUAGES C CXX)
find_package(liggghts-intruder REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE liggghts-intruder::intruder_styles)
