# rovlab_embed(TARGET_SOURCE_VAR NAMESPACE FUNCTION_NAME FILE...): generates a .cpp that defines
#   std::span<const rovlab::io::EmbeddedFile> NAMESPACE::FUNCTION_NAME();
# (NAMESPACE: that of the target the file is compiled into, e.g. rovlab::io)
# holding each file's base name and contents, so presets and migrations live inside the binary.
# The generated file is rebuilt when any input changes.
function(rovlab_embed out_var namespace function_name)
  set(out "${CMAKE_CURRENT_BINARY_DIR}/embedded_${function_name}.cpp")
  add_custom_command(
    OUTPUT "${out}"
    COMMAND ${CMAKE_COMMAND} -DOUT=${out} -DFUNCTION=${function_name} -DNAMESPACE=${namespace} "-DFILES=${ARGN}"
            -P "${PROJECT_SOURCE_DIR}/cmake/embed_run.cmake"
    DEPENDS ${ARGN} "${PROJECT_SOURCE_DIR}/cmake/embed_run.cmake"
    COMMENT "Embedding ${function_name}"
    VERBATIM)
  set(${out_var} "${out}" PARENT_SCOPE)
endfunction()
