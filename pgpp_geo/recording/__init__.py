"""What a person looks at: the rerun recorder, the viewer, pictures."""
