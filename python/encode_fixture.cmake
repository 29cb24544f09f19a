# cmake -DTOOL=wvol -DINPUT=vhm_head.nhdr -DOUTPUT=out.wvol -P encode_fixture.cmake
# Encodes INPUT at keep 7 unless OUTPUT is newer; without INPUT, says so and writes nothing.
if(NOT EXISTS "${INPUT}")
  message(STATUS "${INPUT} not found: the tests that read it will skip")
  return()
endif()
if(EXISTS "${OUTPUT}" AND "${OUTPUT}" IS_NEWER_THAN "${TOOL}" AND "${OUTPUT}" IS_NEWER_THAN "${INPUT}")
  return()
endif()
execute_process(COMMAND "${TOOL}" encode "${INPUT}" -o "${OUTPUT}" --keep 7 -f -q RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "encoding ${INPUT} failed (${rc})")
endif()
