# estimator_plant_test runs the estimator on the simulated platform: it needs skid_plant too.
if(TARGET estimator_plant_test)
  target_link_libraries(estimator_plant_test PRIVATE skid_plant)
endif()
