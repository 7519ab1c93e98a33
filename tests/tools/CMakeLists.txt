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
# The shared reader of talus's files (tools/talus_h5.py): its helpers, and its declared layout
# against the files the talus binary writes (a shear and a biaxial run, their summaries, an
# analysis file, prepared samples, a contact problem, its solution and trace).
add_test(NAME tools.talus_h5
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_talus_h5.py
                 --talus $<TARGET_FILE:talus>)
set_tests_properties(tools.talus_h5 PROPERTIES LABELS tools TIMEOUT 300)
# The module layering (tools/check_layers.py; the order and the MPI modules are the lists
# TALUS_MODULES and TALUS_MPI_MODULES of the top-level CMakeLists.txt): no wrong-way include,
# no raw MPI outside the MPI modules, every module target linked on exactly what it includes.
add_test(NAME layers.include_order
         COMMAND /usr/bin/python3 -B ${PROJECT_SOURCE_DIR}/tools/check_layers.py
                 --root ${PROJECT_SOURCE_DIR} --report)
set_tests_properties(layers.include_order PROPERTIES LABELS "unit;layers" TIMEOUT 120)
# The check itself on fake trees: a wrong-way include, raw MPI, an unknown folder, an extra
# file and mismatched CMake links must fail, a clean tree must pass.
add_test(NAME layers.check_detects_violations
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_check_layers.py)
set_tests_properties(layers.check_detects_violations PROPERTIES LABELS "unit;layers" TIMEOUT 120)
# No module library needs a symbol that only a module outside its links defines (nm over the
# static libraries): a wrong-way call, which the static link of a program may let through.
set(talus_layer_libs)
foreach(module IN LISTS TALUS_MODULES)
  if(TARGET talus_${module})
    get_target_property(type talus_${module} TYPE)
    if(type STREQUAL "STATIC_LIBRARY")
      list(APPEND talus_layer_libs --lib ${module}=$<TARGET_FILE:talus_${module}>)
    endif()
  endif()
endforeach()
add_test(NAME layers.link_order
         COMMAND /usr/bin/python3 -B ${PROJECT_SOURCE_DIR}/tools/check_layers.py
                 --root ${PROJECT_SOURCE_DIR} ${talus_layer_libs})
set_tests_properties(layers.link_order PROPERTIES LABELS "unit;layers" TIMEOUT 120)
# The landslide cross-sections (tools/cross_section.py): the shipped files rebuilt from their
# arguments, the thesis's geometry, the plot.
add_test(NAME tools.cross_section
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_cross_section.py)
set_tests_properties(tools.cross_section PROPERTIES LABELS tools TIMEOUT 300)
# Pictures of a prepared slope (tools/plot_slope.py): every layer drawn, bad files refused.
add_test(NAME tools.plot_slope
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_plot_slope.py)
set_tests_properties(tools.plot_slope PROPERTIES LABELS tools TIMEOUT 300)
# ParaView opens the XDMF companions (tests/tools/test_paraview.py): a tiny preparation and a
# biaxial run on 2 ranks, each .xdmf read with ParaView's three XDMF readers (Xdmf3ReaderS,
# Xdmf3ReaderT, XDMFReader), each in its own pvpython process with a timeout (a reader's crash
# fails this test, not the suite); times, point counts and arrays against the HDF5 file at the
# first and last frame; a PNG rendered under Xvfb. Skipped (77) without pvpython.
add_test(NAME tools.paraview
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_paraview.py
                 --talus $<TARGET_FILE:talus> --mpiexec ${MPIEXEC_EXECUTABLE})
set_tests_properties(tools.paraview PROPERTIES LABELS tools TIMEOUT 300 SKIP_RETURN_CODE 77
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
# Pictures of a landslide run (tools/plot_landslide.py): the phases found where a synthetic
# run has them, histories, morphology (per-disk state datasets or positions) and the GIF drawn,
# bad files refused.
add_test(NAME tools.plot_landslide
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_plot_landslide.py)
set_tests_properties(tools.plot_landslide PROPERTIES LABELS tools TIMEOUT 300)
# Synthetic accelerograms for [landslide.earthquake] (tools/accelerogram.py) and the shipped one.
add_test(NAME tools.accelerogram
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_accelerogram.py)
set_tests_properties(tools.accelerogram PROPERTIES LABELS tools TIMEOUT 300)
# The full slope's toe (tools/toe_stability.py: limit equilibrium; tools/slope_hold.py: where a
# prepared slope moves in its hold) on closed forms and a synthetic prepared slope.
add_test(NAME tools.toe_stability
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_toe_stability.py)
set_tests_properties(tools.toe_stability PROPERTIES LABELS tools TIMEOUT 300)
# The MPI traffic counter (tools/mpi_traffic.c, preloaded into a 2-rank run) and the
# communication model (tools/comm_model.py) on synthetic measurements.
if(TARGET talus_mpi_traffic)
  add_test(NAME tools.comm_model
           COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/test_comm_model.py
                   --talus $<TARGET_FILE:talus> --lib $<TARGET_FILE:talus_mpi_traffic>)
  set_tests_properties(tools.comm_model PROPERTIES LABELS "tools;mpi" TIMEOUT 300)
endif()
