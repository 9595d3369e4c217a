"""archie_interfaces: The contract between the Archie nodes: topics (name, type, QoS, frame, rate),
vocabularies, stamps, message codecs and node plumbing."""
