"""Rig links: a connected rig as a Source of Measurements (OPC UA with D-WIS names, WITS0, JSON
lines over WebSocket or UDP), and the rig emulator that serves the simulated rig over them.

    from server.riglink.connect import open_link
    link = open_link("wits0://edr.local:5001", scenario)   # or opc.tcp://…, ws://…, udp://…
    link.start()                                           # MappingError if the rig lacks a signal
    twin = Twin(scenario, source=link)                     # the twin runs on the rig's data
"""
