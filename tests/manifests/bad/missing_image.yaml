version: 1
name: berea-crop
