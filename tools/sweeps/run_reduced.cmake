# ctest driver of the `sweeps` test: lbib_sweep --reduced into a fresh OUT, then
# plot.py and check_sweeps.py on it. Any step failing fails the test.
#   cmake -DSWEEP=... -DPYTHON=... -DSRC=tools/sweeps -DOUT=dir -DPLOT=ON|OFF -P run_reduced.cmake
file(REMOVE_RECURSE "${OUT}")
file(MAKE_DIRECTORY "${OUT}")
function(step name)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "sweeps: ${name} failed (${rc})")
  endif()
endfunction()
step(lbib_sweep "${SWEEP}" --reduced "${OUT}")
if(PLOT)
  step(plot.py "${PYTHON}" "${SRC}/plot.py" "${OUT}" "${OUT}/img")
  foreach(png accuracy_taylor_green accuracy_poiseuille accuracy_sphere_drag accuracy_capsule_shear
              stability_map membrane_stiffness accuracy_membrane_interval)
    if(NOT EXISTS "${OUT}/img/${png}.png")
      message(FATAL_ERROR "sweeps: plot.py did not write ${png}.png")
    endif()
  endforeach()
endif()
step(check_sweeps.py "${PYTHON}" "${SRC}/check_sweeps.py" "${OUT}")
