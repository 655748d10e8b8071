name: [lift
scene: {
