objects: [
