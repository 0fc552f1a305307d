# The point mass's distance curriculum.
name: distance
