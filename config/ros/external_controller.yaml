# For a run whose shift controller is an outside node (dct-mount-sim launch ... --without
# shift_controller does this itself): sim_clock follows it on /dct/clutch_command.
/sim_clock:
  ros__parameters:
    external: ["shift_controller"]
