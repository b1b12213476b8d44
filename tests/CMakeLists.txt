# The test suite: a few translation units per area (tests/ mirrors
# include/afford/), Catch2 v2 from Debian, discovered by CTest.
find_package(Catch2 2 REQUIRED CONFIG)
include(Catch)

# The repository describes the software, not how it was made: no rounds of
# work and no citation of a design document outside the repository
# (history goes to CHANGELOG.md, the design to docs/architecture.md).
add_test(NAME no_work_history COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docs/no_work_history.sh)
# A ";" in a Catch2 test name splits it into CTest entries that run nothing.
add_test(NAME test_case_names COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docs/test_case_names.sh)
# The results tables of README.md and docs/results.md are those that
# cmake/results_tables.sh makes from the run kept in docs/results/quick/.
add_test(NAME docs_results_tables
  COMMAND bash ${PROJECT_SOURCE_DIR}/cmake/results_tables.sh --check
    ${PROJECT_SOURCE_DIR}/docs/results/quick ${PROJECT_SOURCE_DIR}/README.md
    ${PROJECT_SOURCE_DIR}/docs/results.md)
add_test(NAME docs_results_tables_sdh2
  COMMAND bash ${PROJECT_SOURCE_DIR}/cmake/results_tables.sh --check
    ${PROJECT_SOURCE_DIR}/docs/results/quick_sdh2 ${PROJECT_SOURCE_DIR}/docs/sdh2.md)
# And a REPORT.md that reproduce writes (a small run: about 30 s).
if(TARGET afford_cli)
  add_test(NAME report_no_work_history
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docs/report_no_work_history.sh
      $<TARGET_FILE:afford_cli> ${CMAKE_CURRENT_BINARY_DIR}/report_no_work_history)
  set_tests_properties(report_no_work_history PROPERTIES TIMEOUT 300)
endif()

add_library(afford_catch_main OBJECT catch_main.cpp)
target_link_libraries(afford_catch_main PUBLIC Catch2::Catch2)
# The tests' own standard: Catch2 defines its std::string_view printer only
# from C++17, and a compiler whose default is older (clang++ 14: C++14)
# would leave the tests' references to it unresolved.
target_compile_features(afford_catch_main PUBLIC cxx_std_20)

# afford_add_test(<name> SOURCES <files...> [LIBS <targets...>])
function(afford_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES} $<TARGET_OBJECTS:afford_catch_main>)
  target_link_libraries(${name} PRIVATE afford::afford Catch2::Catch2 ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE AFFORD_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  afford_target_options(${name})
  catch_discover_tests(${name} PROPERTIES TIMEOUT 600)
endfunction()

afford_add_test(test_core SOURCES core/test_core.cpp)
afford_add_test(test_pipeline SOURCES pipeline/test_pipeline_cache.cpp pipeline/test_pipeline_facade.cpp
  pipeline/test_training_frames.cpp)
# Special files, signals, stale temporaries, bounded and checked inputs.
afford_add_test(test_reliability SOURCES core/test_reliability.cpp)
afford_add_test(test_geometry SOURCES geometry/test_geometry.cpp)
# tests/action and tests/simulation: the gripper templates, candidates and the
# simulator / sensor concepts (no ODE).
afford_add_test(test_action SOURCES action/test_action.cpp simulation/test_simulation.cpp)
afford_add_test(test_evaluation SOURCES evaluation/test_evaluation.cpp
  evaluation/test_scorer_selection.cpp)
afford_add_test(test_prediction SOURCES prediction/test_prediction.cpp)
find_package(ODE REQUIRED)
find_package(CCD REQUIRED)
afford_add_test(test_grasp_simulator SOURCES ode/test_grasp_simulator.cpp LIBS ODE::ODE CCD::CCD)
target_include_directories(test_grasp_simulator PRIVATE ${PROJECT_SOURCE_DIR}/examples)
afford_add_test(test_sdh2 SOURCES ode/test_sdh2.cpp LIBS ODE::ODE CCD::CCD)
target_include_directories(test_sdh2 PRIVATE ${PROJECT_SOURCE_DIR}/examples)
afford_add_test(test_perception SOURCES perception/test_perception.cpp)
afford_add_test(test_object_sets SOURCES geometry/test_object_sets.cpp)
find_package(assimp CONFIG REQUIRED)
afford_add_test(test_world SOURCES ode/test_world.cpp LIBS assimp::assimp)
target_include_directories(test_world PRIVATE ${PROJECT_SOURCE_DIR}/examples)
afford_add_test(test_scene SOURCES scene/test_scene.cpp scene/test_depth_noise.cpp LIBS assimp::assimp)
target_include_directories(test_scene PRIVATE ${PROJECT_SOURCE_DIR}/examples)
afford_add_test(test_learning SOURCES learning/test_learning.cpp learning/test_learning_io.cpp
  learning/test_two_stage.cpp)
# End-to-end pipeline test (needs the ODE simulator from examples/).
find_package(ODE REQUIRED)
find_package(CCD REQUIRED)
afford_add_test(test_e2e SOURCES e2e/test_e2e.cpp e2e/test_learn_choice.cpp LIBS ODE::ODE CCD::CCD
  assimp::assimp)
target_include_directories(test_e2e PRIVATE ${PROJECT_SOURCE_DIR}/examples ${PROJECT_SOURCE_DIR}/examples/cli)
# Grasp CSV rows re-simulated to their own labels (needs the CLI's simulate).
afford_add_test(test_grasp_csv SOURCES e2e/test_grasp_csv.cpp LIBS ODE::ODE CCD::CCD assimp::assimp)
target_include_directories(test_grasp_csv PRIVATE ${PROJECT_SOURCE_DIR}/examples ${PROJECT_SOURCE_DIR}/examples/cli)

# The CLI's small parts without the pipeline: flags, progress (fake clock),
# folders of meshes, outputs that are inputs, plot scripts.
afford_add_test(test_cli SOURCES e2e/test_cli.cpp)
target_include_directories(test_cli PRIVATE ${PROJECT_SOURCE_DIR}/examples/cli)

# The afford binary's exit status for what it refuses before any work.
if(TARGET afford_cli)
  add_test(NAME e2e_cli_exit_codes
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/cli_exit_codes.sh $<TARGET_FILE:afford_cli>
      ${CMAKE_CURRENT_BINARY_DIR}/cli_exit_codes)
  set_tests_properties(e2e_cli_exit_codes PROPERTIES TIMEOUT 300)
  # --hand on learn, predict and evaluate: a database of another hand refused.
  add_test(NAME e2e_cli_hand
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/cli_hand.sh $<TARGET_FILE:afford_cli>
      ${CMAKE_CURRENT_BINARY_DIR}/cli_hand)
  set_tests_properties(e2e_cli_hand PROPERTIES TIMEOUT 600)
  # afford hand: pre-shapes, an object's first held grasp, a CSV row to its label.
  add_test(NAME e2e_cli_hand_picture
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/cli_hand_picture.sh $<TARGET_FILE:afford_cli>
      ${CMAKE_CURRENT_BINARY_DIR}/cli_hand_picture)
  set_tests_properties(e2e_cli_hand_picture PROPERTIES TIMEOUT 300)
endif()

# The CLI's MPI layer as one rank (any build): blobs, serialisation, spread().
afford_add_test(test_mpi_layer SOURCES mpi/test_mpi_layer.cpp)
target_include_directories(test_mpi_layer PRIVATE ${PROJECT_SOURCE_DIR}/examples/cli)

# The MPI driver of the CLI (docs/distributed.md): outputs under 2 ranks are
# byte-identical to one process; a failing rank ends the job cleanly.
if(AFFORD_MPI_ENABLED AND TARGET afford_cli)
  set(_mpi_run ${CMAKE_CURRENT_SOURCE_DIR}/mpi/mpi_run.sh)
  set(_mpi_work ${CMAKE_CURRENT_BINARY_DIR}/mpi_work)
  add_test(NAME mpi_simulate_identical
    COMMAND bash ${_mpi_run} same ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:afford_cli>
      ${_mpi_work}/simulate --out grasps.csv --
      simulate --set box --objects 3 --candidate-frames 2 --threads 1 --no-cache --quiet)
  add_test(NAME mpi_learn_identical
    COMMAND bash ${_mpi_run} same ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:afford_cli>
      ${_mpi_work}/learn --db model.afdb --
      learn --no-choice --set box --objects 3 --relation U2 --sigma 5 --particles 400 --candidate-frames 2
      --threads 1 --no-cache --quiet)
  # Training frames apart from the test frames: every rank senses every
  # object to split its candidates (mpi/learn.hpp); rank 0 scores the
  # selection on every object's test candidates.
  add_test(NAME mpi_learn_identical_train_frames
    COMMAND bash ${_mpi_run} same ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:afford_cli>
      ${_mpi_work}/learn_frames --db model.afdb --
      learn --no-choice --choose-selection --set box --objects 3 --relation U2 --sigma 5
      --particles 400 --voting-particles 4 --test-frames 2 --train-frames 3 --threads 1
      --no-cache --quiet)
  # Stage 1 on the ranks with a rank filter level (the survivors differ per
  # object) and 3 ranks over 4 objects (rank 0 owns two).
  add_test(NAME mpi_learn_identical_support_level
    COMMAND ${CMAKE_COMMAND} -E env MPI_RANKS=3 bash ${_mpi_run} same ${MPIEXEC_EXECUTABLE}
      $<TARGET_FILE:afford_cli> ${_mpi_work}/learn_level --db model.afdb --
      learn --no-choice --set box --objects 4 --relation U2_beta --sigma 5 --particles 400
      --candidate-frames 2 --support-level 0.3 --threshold scott:1 --threads 1 --no-cache --quiet)
  # Global threshold scope: rank 0 runs the whole analysis (its stage 1
  # needs every particle); the database must still be the same bytes.
  add_test(NAME mpi_learn_identical_global_scope
    COMMAND bash ${_mpi_run} same ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:afford_cli>
      ${_mpi_work}/learn_global --db model.afdb --
      learn --no-choice --set box --objects 3 --relation U1 --sigma 5 --particles 400 --candidate-frames 2
      --threshold-scope global --threshold scott:1 --support-level 0.3 --threads 1 --no-cache
      --quiet)
  # learn's choices under the ranks: the rank level of --choose-selection
  # (rank 0 alone, after the spread learning) and the default choice of
  # M, voting particles, scorer and selection (rank 0 alone, before it).
  add_test(NAME mpi_learn_choose_selection_identical
    COMMAND bash ${_mpi_run} same ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:afford_cli>
      ${_mpi_work}/learn_choose --db model.afdb --
      learn --no-choice --choose-selection --set box --objects 4 --relation U2 --sigma 5
      --particles 300 --candidate-frames 2 --threads 1 --no-cache --quiet)
  add_test(NAME mpi_learn_default_choice_identical
    COMMAND bash ${_mpi_run} same ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:afford_cli>
      ${_mpi_work}/learn_default --db model.afdb --
      learn --set box --objects 4 --relation U2 --sigma 5 --particles 300 --candidate-frames 2
      --threads 1 --no-cache --quiet)
  add_test(NAME mpi_learn_shared_cache
    COMMAND bash ${_mpi_run} same ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:afford_cli>
      ${_mpi_work}/learn_cache --db model.afdb --
      learn --no-choice --set box --objects 3 --relation U2_beta --sigma 5 --particles 400
      --candidate-frames 2 --threads 2 --cache ${_mpi_work}/learn_cache/cache --quiet)
  add_test(NAME mpi_cache_concurrent
    COMMAND bash ${_mpi_run} cache ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:afford_cli>
      ${_mpi_work}/cache --
      simulate --set box --objects 2 --candidate-frames 2 --threads 1 --quiet)
  add_test(NAME mpi_fault_names_rank_and_object
    COMMAND bash ${_mpi_run} fault ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:afford_cli>
      ${_mpi_work}/fault)
  # 3 ranks: the simulation's chunks (one candidate frame each) fall on the
  # ranks unevenly within objects; the files must still be the same bytes.
  add_test(NAME mpi_simulate_identical_3_ranks
    COMMAND ${CMAKE_COMMAND} -E env MPI_RANKS=3 bash ${_mpi_run} same ${MPIEXEC_EXECUTABLE}
      $<TARGET_FILE:afford_cli> ${_mpi_work}/simulate3 --out grasps.csv --
      simulate --set box --objects 2 --candidate-frames 3 --threads 1 --no-cache --quiet)
  add_test(NAME mpi_learn_identical_3_ranks
    COMMAND ${CMAKE_COMMAND} -E env MPI_RANKS=3 bash ${_mpi_run} same ${MPIEXEC_EXECUTABLE}
      $<TARGET_FILE:afford_cli> ${_mpi_work}/learn3 --db model.afdb --
      learn --no-choice --set box --objects 2 --relation U2 --sigma 5 --particles 400 --candidate-frames 3
      --threads 2 --no-cache --quiet)
  add_test(NAME mpi_evaluate_identical
    COMMAND bash ${_mpi_run} evaluate ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:afford_cli>
      ${_mpi_work}/evaluate)
  add_test(NAME mpi_reproduce_identical
    COMMAND bash ${_mpi_run} reproduce ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:afford_cli>
      ${_mpi_work}/reproduce -- --quick --sets box --objects 4 --threads 1 --no-cache --quiet)
  # A step rank 0 alone does between collectives fails: every rank ends.
  add_test(NAME mpi_root_failure_ends_every_rank
    COMMAND bash ${_mpi_run} rootfail ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:afford_cli>
      ${_mpi_work}/rootfail)
  add_test(NAME mpi_prints_once
    COMMAND bash ${_mpi_run} once ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:afford_cli>
      ${_mpi_work}/once)
  set_tests_properties(mpi_simulate_identical mpi_learn_identical mpi_learn_shared_cache
    mpi_cache_concurrent mpi_fault_names_rank_and_object mpi_simulate_identical_3_ranks
    mpi_learn_identical_3_ranks mpi_evaluate_identical mpi_reproduce_identical mpi_prints_once
    mpi_root_failure_ends_every_rank mpi_learn_identical_support_level
    mpi_learn_identical_global_scope PROPERTIES TIMEOUT 120 LABELS mpi)
  # Two reproduce runs: about 40 s on an idle 2-core machine, 80 s measured busy.
  set_tests_properties(mpi_reproduce_identical PROPERTIES TIMEOUT 300)
endif()
