camera: {location: [0, 1, -3], look_at: [0, 1, 0]}
materials: {grey: {type: diffuse, reflectance: 0.5}}
objects: [{type: sphere, center: [0, 1, 0], radius: 0.5, material: grey}]
render: {integrator: ppm, photons: -5}
