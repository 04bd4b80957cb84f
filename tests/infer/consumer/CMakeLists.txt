# A project outside pdma that uses the installed package, as a user would.
cmake_minimum_required(VERSION 3.25)
project(pdma_consumer LANGUAGES CXX)
find_package(pdma 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE pdma::infer)
