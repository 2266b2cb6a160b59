# Unit tests of the core library (src/, include/skid): milliseconds each, no sockets, no
# processes. Labels: unit and the module's name.
# Without Ipopt the files whose tests all need the Ipopt backend are left out; the Ipopt cases of
# mixed files are compiled out by SKID_WITH_IPOPT.
set(_ipopt_only solver_test rti_test controller_test)
if(NOT SKID_WITH_IPOPT)
  message(STATUS "SKID_WITH_IPOPT=OFF: not registering ${_ipopt_only} and the Ipopt cases of "
                 "closedloop_test and daemon_alloc_test")
endif()
# unit_test(<name> <module> <links...>): tests/unit/<name>.cpp, labels unit and <module>.
function(unit_test name module)
  if(NOT SKID_WITH_IPOPT AND name IN_LIST _ipopt_only)
    return()
  endif()
  skid_gtest(${name}.cpp LINKS ${ARGN} LABELS "unit;${module}")
  # Ipopt's own timing costs ~20 % of a call (far more on a loaded machine): the Ipopt test
  # executables opt in to the wall clock like the daemon, so their run times stay as they were.
  if(SKID_WITH_IPOPT AND name IN_LIST _ipopt_only)
    target_sources(${name} PRIVATE $<TARGET_OBJECTS:skid_ipopt_wall_clock>)
  endif()
endfunction()

unit_test(check_test check skid_check)
unit_test(config_test config skid_config skid_app_config)
unit_test(controller_test controller skid_controller)
unit_test(controller_floor_test controller skid_controller)
unit_test(estimator_test estimator skid_estimator)
unit_test(estimator_filter_test estimator skid_estimator)
unit_test(estimator_plant_test estimator skid_estimator skid_plant)
unit_test(metrics_test metrics skid_metrics)
unit_test(model_test model skid_model)
unit_test(ocp_test ocp skid_ocp)
unit_test(plant_test plant skid_plant)
unit_test(plant_random_test plant skid_plant)
unit_test(plant_vslam_error_test plant skid_plant)
unit_test(protocol_test protocol skid_protocol)
unit_test(rti_test rti skid_rti)
unit_test(rti_alloc_test rti skid_rti)
unit_test(rti_objective_test rti skid_rti)
unit_test(rti_qp_test rti skid_rti)
unit_test(solver_test solver skid_solver)
unit_test(text_file_test text skid_core)
unit_test(trajectory_test trajectory skid_trajectory)
unit_test(trajectory_creep_test trajectory skid_trajectory)
unit_test(trajectory_feasibility_test trajectory skid_trajectory)
unit_test(trajectory_ramp_test trajectory skid_trajectory)
unit_test(trajectory_rows_test trajectory skid_trajectory)
unit_test(trajectory_wheel_floor_test trajectory skid_trajectory)
unit_test(triple_buffer_test triple skid_core)
