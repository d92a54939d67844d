# libFuzzer targets (clang only): configure a separate build with scripts/fuzz, which sets
# CXX=clang++ and instruments every library with -fsanitize=fuzzer-no-link,address,undefined.
function(rovlab_fuzz name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

rovlab_fuzz(fuzz_documents fuzz_documents.cpp rovlab_io)
rovlab_fuzz(fuzz_run_import fuzz_run_import.cpp rovlab_io)
rovlab_fuzz(fuzz_http_routing fuzz_http_routing.cpp rovlab_net)
rovlab_fuzz(fuzz_ws_messages fuzz_ws_messages.cpp rovlab_live)
# issue 11: documents nested up to 200,000 levels, expanded from small inputs, through every parser
rovlab_fuzz(fuzz_json_nesting fuzz_json_nesting.cpp rovlab_net)
