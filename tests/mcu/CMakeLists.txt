# The bare-metal programs under qemu-system-arm (label mcu): no malloc in the map file, their
# sizes, and what each reports (golden vectors, the learner, instruction counts).
find_program(SOLAR_QEMU_ARM qemu-system-arm REQUIRED)
find_program(SOLAR_ARM_SIZE arm-none-eabi-size REQUIRED)
foreach(variant fixed float)
  add_test(NAME Mcu.${variant}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_mcu.sh $<TARGET_FILE:solar-mcu-${variant}>
                   ${CMAKE_BINARY_DIR}/bin/solar-mcu-${variant}.map ${SOLAR_QEMU_ARM}
                   ${SOLAR_ARM_SIZE})
  set_tests_properties(Mcu.${variant} PROPERTIES LABELS mcu TIMEOUT 300)
endforeach()
