version: 1
name: "corpus\n"
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
edits: []
