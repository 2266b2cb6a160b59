# estimator-bench: the estimator's cost per control cycle (docs/estimation.md). Not installed.
add_executable(estimator-bench main.cpp)
target_link_libraries(estimator-bench PRIVATE skid_estimator skid_plant)
