# Python post-processing tools (tools/mohr_coulomb.py, tools/plot_biaxial.py), tested on
# synthetic data with Debian's python3 (numpy, h5py, matplotlib).
add_test(NAME tools.mohr_coulomb
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_mohr_coulomb.py)
set_tests_properties(tools.mohr_coulomb PROPERTIES LABELS tools TIMEOUT 300)
# The biaxial-study job scripts (jobs/biaxial_study), without SLURM and with a stand-in talus.
add_test(NAME tools.biaxial_study
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_study.py biaxial)
set_tests_properties(tools.biaxial_study PROPERTIES LABELS tools TIMEOUT 300)
# The simple-shear-study job scripts (jobs/shear_study), without SLURM and with a stand-in talus.
add_test(NAME tools.shear_study
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_study.py shear)
set_tests_properties(tools.shear_study PROPERTIES LABELS tools TIMEOUT 300)
# The simple-shear plots (tools/plot_shear.py, tools/plot_microstructure.py) on a synthetic run,
# summary and analysis file.
add_test(NAME tools.shear_plots
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_shear_plots.py)
set_tests_properties(tools.shear_plots PROPERTIES LABELS tools TIMEOUT 300)
# The study-level figures and fits (tools/study_figures.py) on synthetic studies with known laws.
add_test(NAME tools.study_figures
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_study_figures.py)
set_tests_properties(tools.study_figures PROPERTIES LABELS tools TIMEOUT 300)
# The shear-band measurement (tools/shear_bands.py) on synthetic runs with known bands.
add_test(NAME tools.shear_bands
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_shear_bands.py)
set_tests_properties(tools.shear_bands PROPERTIES LABELS tools TIMEOUT 300)
