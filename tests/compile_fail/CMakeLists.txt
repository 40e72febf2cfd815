# SPDX-License-Identifier: MIT
# Compile-fail tests: a tiny project instantiates ShieldedController with broken components;
# each test builds one of its targets and passes only if the compiler's output names the unmet
# requirement (PASS_REGULAR_EXPRESSION ignores the exit code, and the static_assert text
# appears only when compilation fails). The "good" case must build: it proves the project and
# include paths work, so a failure elsewhere is the requirement and not the set-up.
set(cf_src ${CMAKE_CURRENT_SOURCE_DIR}/project)
set(cf_bin ${CMAKE_CURRENT_BINARY_DIR}/project)

add_test(NAME compile_fail_configure
  COMMAND ${CMAKE_COMMAND} -S ${cf_src} -B ${cf_bin} -G ${CMAKE_GENERATOR}
          -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER} -DCMAKE_BUILD_TYPE=Release
          -DGRIDSHIELD_SOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DCMAKE_PREFIX_PATH=${CMAKE_PREFIX_PATH})
set_tests_properties(compile_fail_configure PROPERTIES
  FIXTURES_SETUP gridshield_compile_fail LABELS "static;compile_fail")

# case name -> regular expression the compiler output must contain
set(cf_cases
  "no_reset|PolicyFor requirement 3: pi\\.reset\\(\\) is not callable"
  "throwing_act|Policy::act must be noexcept"
  "bool_act|Policy::act must return gridshield::ActStatus"
  "not_fallback|must opt in with .static constexpr bool is_fallback = true."
  "bool_verifier|Verifier::check must return gridshield::Verdict"
  "nameless_verifier|VerifierFor requirement 3"
  "throwing_plant|Plant requirement 3: noexcept")
foreach(entry IN LISTS cf_cases)
  string(FIND "${entry}" "|" bar)
  string(SUBSTRING "${entry}" 0 ${bar} case)
  math(EXPR start "${bar} + 1")
  string(SUBSTRING "${entry}" ${start} -1 regex)
  add_test(NAME compile_fail_${case}
    COMMAND ${CMAKE_COMMAND} --build ${cf_bin} --target cf_${case})
  set_tests_properties(compile_fail_${case} PROPERTIES
    FIXTURES_REQUIRED gridshield_compile_fail LABELS "static;compile_fail"
    RESOURCE_LOCK gridshield_compile_fail_tree  # one build at a time in the shared tree
    PASS_REGULAR_EXPRESSION "${regex}")
endforeach()

add_test(NAME compile_fail_control_good COMMAND ${CMAKE_COMMAND} --build ${cf_bin} --target cf_good)
set_tests_properties(compile_fail_control_good PROPERTIES
  FIXTURES_REQUIRED gridshield_compile_fail LABELS "static;compile_fail"
  RESOURCE_LOCK gridshield_compile_fail_tree)
