# tools/plot_results.py (docs/plots.md): a synthetic run directory with known values through
# --report and --cdf. Label plots. Needs only Debian's python3-matplotlib and python3-numpy, so it
# runs in every build; the figures are written with the Agg backend (no display).
add_test(NAME plot_results
         COMMAND ${SKID_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/plot_results_test.py
                 --source-dir ${PROJECT_SOURCE_DIR})
set_tests_properties(plot_results PROPERTIES LABELS plots TIMEOUT 300)
