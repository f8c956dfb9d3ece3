function(grainflow_example name)
    add_executable(${name} ${name}.cpp)
    target_link_libraries(${name} PRIVATE grainflow::grainflow grainflow_project_options)
endfunction()

grainflow_example(settle_box)
grainflow_example(lateral_orifice)
grainflow_example(two_orifices)
grainflow_example(fit_events)
