# Fanuc-numbered controller parameters: typed, range-checked, lockable (PWE)
# store with an audit log and atomic persistence. Below tools/: no printing,
# no clock. May use kinematics (the P1970x belief model), diag, and offsets
# for its atomic_write.
add_library(pivot_params STATIC src/store.cpp)
target_include_directories(pivot_params PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pivot_params PUBLIC pivot_kinematics pivot_diag PRIVATE pivot_offsets)
