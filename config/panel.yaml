# The operator panel (scara_panel): where its page is served.
/**:
  ros__parameters:
    # this machine only; "0.0.0.0" serves every interface (anyone on the network can drive
    # the arm: only where that is wanted)
    host: "127.0.0.1"
    # TCP port; assumed free on a development machine
    port: 8080
